<?xml version="1.0"?>
<!--
  lab/robot_sim.launch: the robot of a graph spread over several machines (docs/README_lab.md):
  the simulated TurtleBot3 Burger, standing for the real robot's turtlebot3_bringup. Its cmd_vel
  watchdog (config/robot_sim.yaml's cmd_timeout_s) stops it when the PC's commands stop coming,
  a cut network included.

    export ROS_MASTER_URI=http://192.168.1.2:11311 ROS_IP=192.168.1.3
    roslaunch trajectory_tracking robot_sim.launch trajectory:=circle_tb3

  It stays up until stopped (Ctrl-C): the robot of several runs.
-->
<launch>
  <arg name="trajectory" default="circle_tb3" doc="start the robot at this trajectory's start (lab/pc.launch's trajectory)"/>
  <arg name="start_dx" default="0.05" doc="base-point start offset along x [m]"/>
  <arg name="start_dy" default="0.0" doc="base-point start offset along y [m]"/>
  <arg name="start_dtheta" default="0.0" doc="heading offset from the trajectory's initial direction [rad]"/>
  <arg name="noise_v" default="0.01" doc="actuation noise bound on v [m/s]"/>
  <arg name="noise_w" default="0.05" doc="actuation noise bound on w [rad/s]"/>
  <arg name="noise_model" default="smooth" doc="smooth | uniform"/>
  <arg name="model" default="kinematic" doc="robot_sim's robot: kinematic | burger (calibrated actuation, config/burger_model.yaml; its noise bounds replace noise_v/noise_w)"/>
  <arg name="seed" default="0" doc="seed of the robot's noise"/>
  <arg name="base_link_tf" default="true" doc="publish the static TF base_footprint -> base_link (z 0.010 m, as turtlebot3_description's Burger)"/>
  <arg name="robot_sim_extra" default="{}" doc="YAML dict of extra robot_sim private params"/>
  <arg name="bag_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="unused here (recording runs on the PC: lab/pc.launch record:=true)"/>
  <arg name="output" default="screen" doc="node output: screen | log"/>

  <!-- set (to its default): otherwise every rospy log call asks the master for it (rospy caches
       only a parameter that exists), and a node cut off from the master freezes in its first log
       line until TCP gives up (docs/README_lab.md, "A cut network") -->
  <param name="/rosout_disable_topics_generation" value="false"/>

  <include file="$(find trajectory_tracking)/launch/sim.launch">
    <arg name="executor" value="false"/>
    <arg name="mocap_sim" value="false"/>
    <arg name="link" value="false"/>
    <arg name="trajectory" value="$(arg trajectory)"/>
    <arg name="start_dx" value="$(arg start_dx)"/>
    <arg name="start_dy" value="$(arg start_dy)"/>
    <arg name="start_dtheta" value="$(arg start_dtheta)"/>
    <arg name="noise_v" value="$(arg noise_v)"/>
    <arg name="noise_w" value="$(arg noise_w)"/>
    <arg name="noise_model" value="$(arg noise_model)"/>
    <arg name="model" value="$(arg model)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="base_link_tf" value="$(arg base_link_tf)"/>
    <arg name="robot_sim_extra" value="$(arg robot_sim_extra)"/>
    <arg name="output" value="$(arg output)"/>
    <arg name="record" value="false"/>
    <arg name="bag_dir" value="$(arg bag_dir)"/>
  </include>

  <!-- an unknown name:=value on the command line ends the launch (roslaunch alone ignores it):
       scripts/check_launch_args, docs/README_graph.md ("Launch arguments") -->
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_robot_sim" required="true"
        args="--node $(dirname)/robot_sim.launch"/>
</launch>
