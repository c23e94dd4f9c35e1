<?xml version="1.0"?>
<!--
  lab/pc.launch: the lab PC of a graph spread over several machines (docs/README_lab.md): the
  executor. The ROS master (roscore) runs on this PC too; robot_sim runs on the robot
  (lab/robot_sim.launch, or turtlebot3_bringup on a real TurtleBot3), mocap_sim and the link on
  the motion-capture machine (lab/mocap_sim.launch). Every machine exports ROS_MASTER_URI (this
  PC's address) and ROS_IP (its own address) before roslaunch.

    export ROS_MASTER_URI=http://192.168.1.2:11311 ROS_IP=192.168.1.2
    roscore &
    roslaunch trajectory_tracking pc.launch trajectory:=circle_tb3
    roslaunch trajectory_tracking pc.launch planner:=true                   # draw it in the planner window
    roslaunch trajectory_tracking pc.launch planner:=true headless:=true load:=circle_tb3 send:=true

  The run ends on this PC when the trajectory ends (the executor is required); the other
  machines' launches stay up for the next run.
-->
<launch>
  <arg name="trajectory" default="circle_tb3" doc="shipped trajectory name or CSV path (lab/robot_sim.launch must start the robot at the same one)"/>
  <arg name="controller" default="robust" doc="the executor's controller, a registry name (lab/mocap_sim.launch must be given the same)"/>
  <arg name="heading_source" default="orientation" doc="orientation | two_points | estimate"/>
  <arg name="estimator" default="" doc="empty: the heading source alone; or a pose estimator (orientation | two_points | estimate | ekf)"/>
  <arg name="pose_timeout" default="" doc="executor watchdog: no fresh pose for this long -> zero velocity [s]; empty: config/executor.yaml's pose_timeout_s"/>
  <arg name="output_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="executor's run summary / figure directory (default: $ROS_HOME/trajectory_tracking, ROS_HOME defaulting to ~/.ros)"/>
  <!-- the executor's assumptions on the other machines' settings (equal to theirs) -->
  <arg name="noise_v" default="0.01" doc="the robot's actuation noise bound on v [m/s] (lab/robot_sim.launch's)"/>
  <arg name="noise_w" default="0.05" doc="the robot's actuation noise bound on w [rad/s] (lab/robot_sim.launch's)"/>
  <arg name="mocap_rate" default="10.0" doc="mocap rate [Hz] (lab/mocap_sim.launch's)"/>
  <arg name="delay" default="0.0" doc="link delay [s] (lab/mocap_sim.launch's)"/>
  <arg name="jitter" default="0.0" doc="link jitter [s] (lab/mocap_sim.launch's)"/>
  <arg name="executor_required" default="true" doc="the run ends when the executor exits"/>
  <arg name="executor_extra" default="{}" doc="YAML dict of extra executor private params, e.g. {k: 1.0}"/>
  <arg name="record" default="false" doc="record a bag of the whole graph in bag_dir (launch/record.launch, on this PC)"/>
  <arg name="bag_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="directory of the bags when record:=true (default: $ROS_HOME/trajectory_tracking, ROS_HOME defaulting to ~/.ros)"/>
  <!-- the hand-drawn planner on this PC (docs/README_planner.md) -->
  <arg name="planner" default="false" doc="also the hand-drawn planner window: the executor then takes its trajectory from it (trajectory is ignored) and stays up between runs"/>
  <arg name="load" default="" doc="planner: trajectory file or shipped name loaded at start (and by the l key)"/>
  <arg name="send" default="false" doc="planner: send the loaded trajectory by itself once the robot's pose and the executor are there (one space press)"/>
  <arg name="headless" default="false" doc="planner: no window (SDL_VIDEODRIVER=dummy); with load and send:=true a run without a screen"/>
  <arg name="_executor_trajectory" value="$(eval '' if arg('planner') else arg('trajectory'))"/>
  <arg name="output" default="screen" doc="node output: screen | log"/>

  <!-- set (to its default): otherwise every rospy log call asks the master for it (rospy caches
       only a parameter that exists), and a node cut off from the master freezes in its first log
       line until TCP gives up (docs/README_lab.md, "A cut network") -->
  <param name="/rosout_disable_topics_generation" value="false"/>

  <include file="$(find trajectory_tracking)/launch/sim.launch">
    <arg name="robot_sim" value="false"/>
    <arg name="mocap_sim" value="false"/>
    <arg name="link" value="false"/>
    <arg name="base_link_tf" value="false"/>
    <arg name="trajectory" value="$(arg _executor_trajectory)"/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="heading_source" value="$(arg heading_source)"/>
    <arg name="estimator" value="$(arg estimator)"/>
    <arg name="pose_timeout" value="$(arg pose_timeout)"/>
    <arg name="output_dir" value="$(arg output_dir)"/>
    <arg name="noise_v" value="$(arg noise_v)"/>
    <arg name="noise_w" value="$(arg noise_w)"/>
    <arg name="mocap_rate" value="$(arg mocap_rate)"/>
    <arg name="delay" value="$(arg delay)"/>
    <arg name="jitter" value="$(arg jitter)"/>
    <arg name="executor_required" value="$(arg executor_required)"/>
    <arg name="executor_extra" value="$(arg executor_extra)"/>
    <arg name="output" value="$(arg output)"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="bag_dir" value="$(arg bag_dir)"/>
  </include>

  <!-- with the planner the executor stays up after a run, for the next drawing -->
  <param if="$(arg planner)" name="/executor/exit_on_finish" value="false"/>
  <!-- nice: the window yields the CPU to the executor's 120 Hz loop on a small machine; required:
       closing it (or Escape) ends the launch, the robot stopped -->
  <node if="$(arg planner)" pkg="trajectory_tracking" type="planner" name="planner" required="true"
        output="$(arg output)" args="$(eval '--send' if arg('send') else '')" launch-prefix="nice -n 10">
    <env if="$(arg headless)" name="SDL_VIDEODRIVER" value="dummy"/>
    <rosparam command="load" file="$(find trajectory_tracking)/config/planner.yaml"/>
    <param name="controller" value="$(arg controller)"/>
    <param name="load_file" value="$(arg load)"/>
    <param name="load_at_start" value="$(eval arg('load') != '')"/>
  </node>

  <!-- an unknown name:=value on the command line ends the launch (roslaunch alone ignores it):
       scripts/check_launch_args, docs/README_graph.md ("Launch arguments") -->
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_pc" required="true"
        args="--node $(dirname)/pc.launch"/>
</launch>
