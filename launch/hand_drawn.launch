<?xml version="1.0"?>
<!--
  hand_drawn.launch: the hand-drawn trajectory planner window on the simulated robot (default)
  or on a real TurtleBot3 + OptiTrack (hardware:=true).

    roslaunch trajectory_tracking hand_drawn.launch
    roslaunch trajectory_tracking hand_drawn.launch controller:=intermittent
    roslaunch trajectory_tracking hand_drawn.launch arena_width:=3 arena_height:=2 load:=city_street_tb3
    roslaunch trajectory_tracking hand_drawn.launch hardware:=true server:=192.168.1.2

  The executor takes its trajectory from the `trajectory` topic (its ~trajectory param empty),
  starts on receipt and stays up between runs (exit_on_finish false). The planner is required:
  closing its window (or Escape) ends the launch, the executor publishes zero on shutdown and
  the robot's cmd_vel watchdog stops it (see docs/README_planner.md).
-->
<launch>
  <arg name="hardware" default="false" doc="true: real TurtleBot3 + OptiTrack (hardware.launch) instead of the simulator"/>
  <arg name="controller" default="robust" doc="the executor's controller, a registry name (config/executor.yaml lists them)"/>
  <arg name="heading_source" default="orientation" doc="orientation | two_points | estimate"/>
  <arg name="estimator" default="" doc="empty: the heading source alone; or a pose estimator (orientation | two_points | estimate | ekf)"/>
  <!-- Fixed gains by default, so that the speed cap depends on where the drawing starts
       (v_r <= min(v_max, l w_max) - k min(m, e0), (2.15)); empty k and m: tuned by (2.18) per trajectory. -->
  <arg name="k" default="1.0" doc="gain k [1/s] of (2.8) for the executor and the preview; empty: tuned by (2.18)"/>
  <arg name="m" default="0.05" doc="saturation m [m] of (2.8); empty: tuned by (2.18)"/>
  <!-- arena (to scale in the window) -->
  <arg name="arena_width" default="1.5" doc="arena width [m]"/>
  <arg name="arena_height" default="1.5" doc="arena height [m]"/>
  <arg name="arena_x_min" default="$(eval -0.5 * float(arg('arena_width')))" doc="world x of the arena's left edge [m]"/>
  <arg name="arena_y_min" default="$(eval -0.5 * float(arg('arena_height')))" doc="world y of the arena's bottom edge [m]"/>
  <arg name="load" default="" doc="trajectory file or shipped name for the l key (and loaded at start when set)"/>
  <arg name="speed" default="0.05" doc="initial speed [m/s]"/>
  <!-- simulated robot (ignored with hardware:=true) -->
  <arg name="start_x" default="0.0" doc="simulated robot's initial centroid x [m]"/>
  <arg name="start_y" default="0.0" doc="simulated robot's initial centroid y [m]"/>
  <arg name="start_theta" default="0.0" doc="simulated robot's initial heading [rad]"/>
  <arg name="noise_v" default="0.01" doc="actuation noise bound on v [m/s]"/>
  <arg name="noise_w" default="0.05" doc="actuation noise bound on w [rad/s]"/>
  <arg name="delay" default="0.0" doc="link delay [s]"/>
  <arg name="drop" default="0.0" doc="link drop probability"/>
  <arg name="seed" default="0" doc="noise seed"/>
  <arg name="rviz" default="false" doc="also start RViz"/>
  <arg name="output_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="executor's run outputs (each run overwrites; default: $ROS_HOME/trajectory_tracking, ROS_HOME defaulting to ~/.ros)"/>
  <arg name="record" default="false" doc="record a bag in bag_dir"/>
  <arg name="bag_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="directory of the bags when record:=true (default: $ROS_HOME/trajectory_tracking)"/>
  <arg name="base_link_tf" default="true" doc="publish the static TF base_footprint -> base_link (hardware: false when the robot's robot_state_publisher does)"/>
  <!-- hardware -->
  <arg name="server" default="" doc="OptiTrack / VRPN server address (hardware:=true)"/>
  <arg name="vrpn" default="true" doc="hardware: start vrpn_client_ros here (false: it runs elsewhere)"/>
  <arg name="base_body" default="zb" doc="mocap rigid body at the base point (the planner displays it)"/>
  <arg name="cmd_vel_topic" default="/cmd_vel" doc="hardware: where the robot listens (the planner's stop too)"/>
  <!-- the planner -->
  <arg name="planner_args" default="" doc="extra planner command-line arguments, e.g. --screenshot /tmp/p.png"/>

  <arg name="executor_extra"
       default="$(eval '{trajectory: &quot;&quot;, exit_on_finish: false, start_on: receipt, k: %s, m: %s}' % (arg('k') or '&quot;&quot;', arg('m') or '&quot;&quot;'))"/>

  <include unless="$(arg hardware)" file="$(find trajectory_tracking)/launch/sim.launch">
    <arg name="trajectory" value=""/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="heading_source" value="$(arg heading_source)"/>
    <arg name="estimator" value="$(arg estimator)"/>
    <arg name="noise_v" value="$(arg noise_v)"/>
    <arg name="noise_w" value="$(arg noise_w)"/>
    <arg name="delay" value="$(arg delay)"/>
    <arg name="drop" value="$(arg drop)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="bag_dir" value="$(arg bag_dir)"/>
    <arg name="base_link_tf" value="$(arg base_link_tf)"/>
    <arg name="output_dir" value="$(arg output_dir)"/>
    <arg name="executor_extra" value="$(arg executor_extra)"/>
    <arg name="robot_sim_extra"
         value="{initial_x_m: $(arg start_x), initial_y_m: $(arg start_y), initial_theta_rad: $(arg start_theta)}"/>
  </include>

  <include if="$(arg hardware)" file="$(find trajectory_tracking)/launch/hardware.launch">
    <arg name="trajectory" value=""/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="heading_source" value="$(arg heading_source)"/>
    <arg name="estimator" value="$(arg estimator)"/>
    <arg name="server" value="$(arg server)"/>
    <arg name="vrpn" value="$(arg vrpn)"/>
    <arg name="base_body" value="$(arg base_body)"/>
    <arg name="cmd_vel_topic" value="$(arg cmd_vel_topic)"/>
    <arg name="delay" value="$(arg delay)"/>
    <arg name="drop" value="$(arg drop)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="bag_dir" value="$(arg bag_dir)"/>
    <arg name="base_link_tf" value="$(arg base_link_tf)"/>
    <arg name="output_dir" value="$(arg output_dir)"/>
    <arg name="executor_extra" value="$(arg executor_extra)"/>
  </include>

  <!-- nice: the window yields the CPU to the executor's 120 Hz loop on a small machine -->
  <node pkg="trajectory_tracking" type="planner" name="planner" required="true" output="screen"
        args="$(arg planner_args)" launch-prefix="nice -n 10">
    <rosparam command="load" file="$(find trajectory_tracking)/config/planner.yaml"/>
    <param name="arena_width_m" value="$(arg arena_width)"/>
    <param name="arena_height_m" value="$(arg arena_height)"/>
    <param name="arena_x_min_m" value="$(arg arena_x_min)"/>
    <param name="arena_y_min_m" value="$(arg arena_y_min)"/>
    <param name="speed_mps" value="$(arg speed)"/>
    <param name="controller" value="$(arg controller)"/>
    <param name="load_file" value="$(arg load)"/>
    <param name="load_at_start" value="$(eval arg('load') != '')"/>
    <param name="k" value="$(arg k)"/>
    <param name="m" value="$(arg m)"/>
    <param name="pose_topic" value="/vrpn_client_node/$(arg base_body)/pose"/>
    <param name="cmd_vel_topic" value="$(eval arg('cmd_vel_topic') if arg('hardware') else 'cmd_vel')"/>
  </node>

  <!-- an unknown name:=value on the command line ends the launch (roslaunch alone ignores it):
       scripts/check_launch_args, docs/README_graph.md ("Launch arguments") -->
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_hand_drawn" required="true"
        args="--node $(dirname)/hand_drawn.launch"/>
</launch>
