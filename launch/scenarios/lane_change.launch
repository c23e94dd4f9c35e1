<?xml version="1.0"?>
<!--
  lane_change.launch: Experiments 4 and 7 at TurtleBot3 scale: a lane change (0.3 m shift) at 0.07 m/s, starting 5 cm to the right of the lane.
  Simulated TurtleBot3 Burger (launch/sim.launch) on the shipped trajectory lane_change_tb3, starting with
  the base point offset by (0.0, -0.05) m from the trajectory's start and the heading 0.0 rad off
  its initial direction. Every other sim.launch argument can be passed through:
    roslaunch trajectory_tracking lane_change.launch controller:=intermittent rviz:=true
-->
<launch>
  <arg name="controller" default="robust" doc="the executor's controller, a registry name (config/executor.yaml lists them)"/>
  <arg name="heading_source" default="orientation" doc="orientation | two_points | estimate"/>
  <arg name="estimator" default="" doc="empty: the heading source alone; or a pose estimator (orientation | two_points | estimate | ekf)"/>
  <arg name="start_dx" default="0.0"/>
  <arg name="start_dy" default="-0.05"/>
  <arg name="start_dtheta" default="0.0"/>
  <arg name="noise_v" default="0.01"/>
  <arg name="noise_w" default="0.05"/>
  <arg name="mocap_noise" default="0.0005"/>
  <arg name="delay" default="0.0"/>
  <arg name="jitter" default="0.0"/>
  <arg name="drop" default="0.0"/>
  <arg name="seed" default="0"/>
  <arg name="record" default="false"/>
  <arg name="rviz" default="false"/>
  <arg name="bag_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="directory of the bags when record:=true (default: $ROS_HOME/trajectory_tracking)"/>
  <arg name="output_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking/lane_change')" doc="executor's run outputs (default: $ROS_HOME/trajectory_tracking/lane_change)"/>
  <include file="$(find trajectory_tracking)/launch/sim.launch">
    <arg name="trajectory" value="lane_change_tb3"/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="heading_source" value="$(arg heading_source)"/>
    <arg name="estimator" value="$(arg estimator)"/>
    <arg name="start_dx" value="$(arg start_dx)"/>
    <arg name="start_dy" value="$(arg start_dy)"/>
    <arg name="start_dtheta" value="$(arg start_dtheta)"/>
    <arg name="noise_v" value="$(arg noise_v)"/>
    <arg name="noise_w" value="$(arg noise_w)"/>
    <arg name="mocap_noise" value="$(arg mocap_noise)"/>
    <arg name="delay" value="$(arg delay)"/>
    <arg name="jitter" value="$(arg jitter)"/>
    <arg name="drop" value="$(arg drop)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="bag_dir" value="$(arg bag_dir)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="output_dir" value="$(arg output_dir)"/>
  </include>

  <!-- an unknown name:=value on the command line ends the launch (roslaunch alone ignores it):
       scripts/check_launch_args, docs/README_graph.md ("Launch arguments") -->
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_lane_change" required="true"
        args="--node $(dirname)/lane_change.launch"/>
</launch>
