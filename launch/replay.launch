<?xml version="1.0"?>
<!--
  replay.launch: watch a recorded run again. Plays BAG with simulated time (rosbag play
  clock, /use_sim_time) into the planner's window (it shows the robot from
  /vrpn_client_node/zb/pose, the executor's reference and status, and the triggers) and, if
  asked, RViz (rviz/tracking.rviz: markers, odom, poses). No executor, link or simulator runs:
  everything comes from the bag.

    roslaunch trajectory_tracking replay.launch bag:=$HOME/.ros/trajectory_tracking/run_2026-01-01-12-00-00.bag
    roslaunch trajectory_tracking replay.launch bag:=run.bag rviz:=true planner:=false rate:=2
    roslaunch trajectory_tracking replay.launch bag:=run.bag loop:=true

  Closing the planner's window ends the replay; with planner:=false the replay ends with the
  bag (unless loop:=true). The numbers of a run come from `report BAG`, which needs no ROS.

  A several-robot bag (multi.launch record:=true: every topic under /tb3_I/, the bodies
  /vrpn_client_node/tb3_I/zb|zc/pose): planner_robot:=I (multi.launch's spelling) shows robot
  tb3_I first, and Tab in the window shows the next robot whose executor/status the bag plays
  (rosbag play publishes every topic of the bag from its start), in multi.launch's 2 m wide
  arena; RViz opens rviz/multi.rviz
  (every robot, fixed frame world) whenever planner_robot is set, also with planner:=false:

    roslaunch trajectory_tracking replay.launch bag:=multi_2026-01-01-12-00-00.bag planner_robot:=1
    roslaunch trajectory_tracking replay.launch bag:=multi.bag planner_robot:=0 planner:=false rviz:=true
-->
<launch>
  <arg name="bag" doc="the bag to replay (required)"/>
  <arg name="planner" default="true" doc="show the run in the planner's window"/>
  <arg name="rviz" default="false" doc="show the run in RViz"/>
  <arg name="rate" default="1.0" doc="playback speed factor"/>
  <arg name="start" default="0.0" doc="start this many seconds into the bag"/>
  <arg name="loop" default="false" doc="play the bag again and again"/>
  <arg name="controller" default="robust" doc="the executor's controller shown by the planner (triggers drawn when it triggers; the bag does not say)"/>
  <arg name="play_args" default="" doc="more rosbag play options, e.g. --topics /cmd_vel /odom"/>
  <arg name="planner_robot" default="" doc="several-robot bag: I shows robot tb3_I first (0 to 3; Tab: the bag's next robot) and RViz uses rviz/multi.rviz; empty: the one-robot layout (unprefixed topics)"/>
  <arg name="rviz_config" default="$(eval 'multi' if str(arg('planner_robot')) else 'tracking')" doc="RViz configuration rviz/NAME.rviz: tracking (one robot) or multi (every robot); default multi when planner_robot is set"/>
  <arg name="planner_args" default="" doc="extra planner command-line arguments, e.g. --screenshot /tmp/p.png"/>

  <arg name="_loop_flag" value="$(eval '-l' if arg('loop') else '')"/>
  <arg name="_play_required" value="$(eval not arg('planner') and not arg('loop'))"/>
  <arg name="_rviz_required" value="$(eval not arg('planner'))"/>
  <!-- planner_robot:=I -> the planner's robot_ns tb3_I; anything but empty or 0..3 stops the launch naming the rule -->
  <arg name="_robot_ns" value="$(eval '' if not str(arg('planner_robot')) else 'tb3_' + str(arg('planner_robot')) if str(arg('planner_robot')) in ('0', '1', '2', '3') else arg('planner_robot_must_be_0_to_3_or_empty'))"/>

  <param name="/use_sim_time" value="true"/>

  <node pkg="rosbag" type="play" name="replay_play" output="screen" required="$(arg _play_required)"
        args="--clock --hz=200 -r $(arg rate) -s $(arg start) $(arg _loop_flag) $(arg bag) $(arg play_args)"/>

  <node if="$(arg planner)" pkg="trajectory_tracking" type="planner" name="planner" output="screen" required="true"
        args="$(arg planner_args)">
    <param name="controller" value="$(arg controller)"/>
    <!-- a several-robot bag: the robot and the arena of multi.launch's planner (2 m wide) -->
    <param if="$(eval arg('_robot_ns') != '')" name="robot_ns" value="$(arg _robot_ns)"/>
    <param if="$(eval arg('_robot_ns') != '')" name="arena_width_m" value="2.0"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" required="$(arg _rviz_required)"
        args="-d $(find trajectory_tracking)/rviz/$(arg rviz_config).rviz"/>

  <!-- an unknown name:=value on the command line ends the launch (roslaunch alone ignores it):
       scripts/check_launch_args, docs/README_graph.md ("Launch arguments") -->
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_replay" required="true"
        args="--node $(dirname)/replay.launch"/>
</launch>
