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

  <arg name="_loop_flag" value="$(eval '-l' if arg('loop') else '')"/>
  <arg name="_play_required" value="$(eval not arg('planner') and not arg('loop'))"/>
  <arg name="_rviz_required" value="$(eval not arg('planner'))"/>

  <param name="/use_sim_time" value="true"/>

  <node pkg="rosbag" type="play" name="replay_play" output="screen" required="$(arg _play_required)"
        args="--clock --hz=200 -r $(arg rate) -s $(arg start) $(arg _loop_flag) $(arg bag) $(arg play_args)"/>

  <node if="$(arg planner)" pkg="trajectory_tracking" type="planner" name="planner" output="screen" required="true">
    <param name="controller" value="$(arg controller)"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" required="$(arg _rviz_required)"
        args="-d $(find trajectory_tracking)/rviz/tracking.rviz"/>

  <!-- an unknown name:=value on the command line ends the launch (roslaunch alone ignores it):
       scripts/check_launch_args, docs/README_graph.md ("Launch arguments") -->
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_replay" required="true"
        args="--node $(dirname)/replay.launch"/>
</launch>
