<?xml version="1.0"?>
<!--
  lab/mocap_sim.launch: the motion-capture machine of a graph spread over several machines
  (docs/README_lab.md): the simulated OptiTrack (mocap_sim, standing for Motive + vrpn_client_ros)
  and the imperfect link. mocap_sim reads the robot's ground truth from robot_sim's odom over the
  network; it sends no frame from odometry older than max_odom_age_s (a robot cut off).

    export ROS_MASTER_URI=http://192.168.1.2:11311 ROS_IP=192.168.1.4
    roslaunch trajectory_tracking mocap_sim.launch controller:=robust

  It stays up until stopped (Ctrl-C).
-->
<launch>
  <arg name="controller" default="robust" doc="the executor's controller (lab/pc.launch's): the link's mode follows it with link_mode auto"/>
  <arg name="mocap_noise" default="0.0005" doc="mocap position noise (std dev per axis) [m]"/>
  <arg name="mocap_rate" default="10.0" doc="mocap rate [Hz]"/>
  <arg name="seed" default="0" doc="the mocap's noise uses seed+1, the link's seed+2 (as sim.launch)"/>
  <arg name="delay" default="0.0" doc="link delay [s]"/>
  <arg name="jitter" default="0.0" doc="link jitter: extra delay uniform in [0, jitter] [s]"/>
  <arg name="drop" default="0.0" doc="link drop probability"/>
  <arg name="link_mode" default="auto"
       doc="auto | stream | on_request; auto: the link asks the registry what the controller needs (on_request when it triggers its measurements)"/>
  <arg name="mocap_sim_extra" default="{}" doc="YAML dict of extra mocap_sim private params"/>
  <arg name="link_extra" default="{}" doc="YAML dict of extra link private params"/>
  <arg name="bag_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="unused here (recording runs on the PC: lab/pc.launch record:=true)"/>
  <arg name="output" default="screen" doc="node output: screen | log"/>

  <!-- set (to its default): otherwise every rospy log call asks the master for it (rospy caches
       only a parameter that exists), and a node cut off from the master freezes in its first log
       line until TCP gives up (docs/README_lab.md, "A cut network") -->
  <param name="/rosout_disable_topics_generation" value="false"/>

  <include file="$(find trajectory_tracking)/launch/sim.launch">
    <arg name="executor" value="false"/>
    <arg name="robot_sim" value="false"/>
    <arg name="base_link_tf" value="false"/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="mocap_noise" value="$(arg mocap_noise)"/>
    <arg name="mocap_rate" value="$(arg mocap_rate)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="delay" value="$(arg delay)"/>
    <arg name="jitter" value="$(arg jitter)"/>
    <arg name="drop" value="$(arg drop)"/>
    <arg name="link_mode" value="$(arg link_mode)"/>
    <arg name="mocap_sim_extra" value="$(arg mocap_sim_extra)"/>
    <arg name="link_extra" value="$(arg link_extra)"/>
    <arg name="output" value="$(arg output)"/>
    <arg name="record" value="false"/>
    <arg name="bag_dir" value="$(arg bag_dir)"/>
  </include>

  <!-- an unknown name:=value on the command line ends the launch (roslaunch alone ignores it):
       scripts/check_launch_args, docs/README_graph.md ("Launch arguments") -->
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_mocap_sim" required="true"
        args="--node $(dirname)/mocap_sim.launch"/>
</launch>
