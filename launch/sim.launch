<?xml version="1.0"?>
<!--
  sim.launch: the embedded default. Simulated TurtleBot3 Burger (robot_sim), simulated
  OptiTrack (mocap_sim), imperfect link (link) and the executor. The run ends by itself when
  the trajectory ends: the executor is required, exits, and roslaunch shuts the graph down
  (the executor prints the summary). The robot's nodes are launch/robot.launch's (included with no
  namespace); mocap_sim, the recorder and RViz are this file's.

    roslaunch trajectory_tracking sim.launch                            # circle_tb3, robust (3.2)
    roslaunch trajectory_tracking sim.launch controller:=intermittent   # link becomes on_request
    roslaunch trajectory_tracking sim.launch trajectory:=lane_change_tb3 delay:=0.2 drop:=0.1
-->
<launch>
  <!-- what to track and how -->
  <arg name="trajectory" default="circle_tb3" doc="shipped trajectory name or CSV path"/>
  <arg name="controller" default="robust" doc="the executor's controller, a registry name (config/executor.yaml lists them)"/>
  <arg name="heading_source" default="orientation" doc="orientation | two_points | estimate"/>
  <arg name="estimator" default="" doc="empty: the heading source alone; or a pose estimator (orientation | two_points | estimate | ekf)"/>
  <arg name="pose_timeout" default="" doc="executor watchdog: no fresh pose for this long -> zero velocity [s]; empty: config/executor.yaml's pose_timeout_s"/>
  <arg name="output_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="executor's run summary / figure directory (default: $ROS_HOME/trajectory_tracking, ROS_HOME defaulting to ~/.ros)"/>
  <!-- robot start: base point at the trajectory's start plus these offsets -->
  <arg name="start_dx" default="0.05" doc="base-point start offset along x [m]"/>
  <arg name="start_dy" default="0.0" doc="base-point start offset along y [m]"/>
  <arg name="start_dtheta" default="0.0" doc="heading offset from the trajectory's initial direction [rad]"/>
  <!-- robot actuation noise (bounds, 3.1) and mocap noise -->
  <arg name="noise_v" default="0.01" doc="actuation noise bound on v [m/s]"/>
  <arg name="noise_w" default="0.05" doc="actuation noise bound on w [rad/s]"/>
  <arg name="noise_model" default="smooth" doc="smooth | uniform"/>
  <arg name="model" default="kinematic" doc="robot_sim's robot: kinematic | burger (calibrated actuation, config/burger_model.yaml; its noise bounds replace noise_v/noise_w)"/>
  <arg name="seed" default="0" doc="seed of the robot's noise (mocap uses seed+1, link seed+2)"/>
  <arg name="mocap_noise" default="0.0005" doc="mocap position noise (std dev per axis) [m]"/>
  <arg name="mocap_rate" default="10.0" doc="mocap rate [Hz]"/>
  <!-- link -->
  <arg name="delay" default="0.0" doc="link delay [s]"/>
  <arg name="jitter" default="0.0" doc="link jitter: extra delay uniform in [0, jitter] [s]"/>
  <arg name="drop" default="0.0" doc="link drop probability"/>
  <arg name="link_mode" default="auto"
       doc="auto | stream | on_request; auto: the link asks the registry what the controller needs (on_request when it triggers its measurements)"/>
  <!-- extras -->
  <arg name="record" default="false" doc="record a bag in bag_dir (launch/record.launch)"/>
  <arg name="bag_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="directory of the bags when record:=true (default: $ROS_HOME/trajectory_tracking, ROS_HOME defaulting to ~/.ros)"/>
  <arg name="base_link_tf" default="true" doc="publish the static TF base_footprint -> base_link (z 0.010 m, as turtlebot3_description's Burger)"/>
  <arg name="rviz" default="false" doc="start RViz with rviz/tracking.rviz"/>
  <arg name="executor" default="true" doc="start the executor (false: bring your own)"/>
  <!-- false: the node runs on another machine of the same master (launch/lab/*.launch) -->
  <arg name="robot_sim" default="true" doc="start robot_sim (false: it runs elsewhere, launch/lab/robot_sim.launch)"/>
  <arg name="mocap_sim" default="true" doc="start mocap_sim (false: it runs elsewhere, launch/lab/mocap_sim.launch)"/>
  <arg name="link" default="true" doc="start the link (false: it runs elsewhere, launch/lab/mocap_sim.launch)"/>
  <arg name="executor_required" default="true" doc="the run ends when the executor exits"/>
  <arg name="executor_extra" default="{}" doc="YAML dict of extra executor private params, e.g. {k: 1.0}"/>
  <arg name="robot_sim_extra" default="{}" doc="YAML dict of extra robot_sim private params"/>
  <arg name="mocap_sim_extra" default="{}" doc="YAML dict of extra mocap_sim private params"/>
  <arg name="link_extra" default="{}" doc="YAML dict of extra link private params"/>
  <arg name="output" default="screen" doc="node output: screen | log"/>
  <!-- derived value ($(eval) must be a whole attribute, so it is computed here) -->
  <arg name="_mocap_seed" value="$(eval int(arg('seed')) + 1)"/>

  <node if="$(arg mocap_sim)" pkg="trajectory_tracking" type="mocap_sim" name="mocap_sim" output="$(arg output)">
    <rosparam command="load" file="$(find trajectory_tracking)/config/mocap_sim.yaml"/>
    <rosparam subst_value="true">
      position_noise_m: $(arg mocap_noise)
      rate_hz: $(arg mocap_rate)
      seed: $(arg _mocap_seed)
    </rosparam>
    <rosparam subst_value="true">$(arg mocap_sim_extra)</rosparam>
  </node>

  <!-- the robot's nodes (robot_sim, link, executor, base_link TF), written once in launch/robot.launch
       (multi.launch includes it once a robot): no namespace, so every name is unprefixed -->
  <include file="$(find trajectory_tracking)/launch/robot.launch">
    <arg name="ns" value=""/>
    <arg name="check_args" value="false"/>
    <arg name="trajectory" value="$(arg trajectory)"/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="heading_source" value="$(arg heading_source)"/>
    <arg name="estimator" value="$(arg estimator)"/>
    <arg name="pose_timeout" value="$(arg pose_timeout)"/>
    <arg name="output_dir" value="$(arg output_dir)"/>
    <arg name="start_dx" value="$(arg start_dx)"/>
    <arg name="start_dy" value="$(arg start_dy)"/>
    <arg name="start_dtheta" value="$(arg start_dtheta)"/>
    <arg name="noise_v" value="$(arg noise_v)"/>
    <arg name="noise_w" value="$(arg noise_w)"/>
    <arg name="noise_model" value="$(arg noise_model)"/>
    <arg name="model" value="$(arg model)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="mocap_rate" value="$(arg mocap_rate)"/>
    <arg name="delay" value="$(arg delay)"/>
    <arg name="jitter" value="$(arg jitter)"/>
    <arg name="drop" value="$(arg drop)"/>
    <arg name="link_mode" value="$(arg link_mode)"/>
    <arg name="record" value="$(arg record)"/>
    <arg name="base_link_tf" value="$(arg base_link_tf)"/>
    <arg name="executor" value="$(arg executor)"/>
    <arg name="robot_sim" value="$(arg robot_sim)"/>
    <arg name="link" value="$(arg link)"/>
    <arg name="executor_required" value="$(arg executor_required)"/>
    <arg name="executor_extra" value="$(arg executor_extra)"/>
    <arg name="robot_sim_extra" value="$(arg robot_sim_extra)"/>
    <arg name="link_extra" value="$(arg link_extra)"/>
    <arg name="output" value="$(arg output)"/>
  </include>

  <!-- Recording (launch/record.launch): BAG_DIR/run_YYYY-MM-DD-HH-MM-SS.bag -->
  <include if="$(arg record)" file="$(find trajectory_tracking)/launch/record.launch">
    <arg name="sim" value="true"/>
    <arg name="bag_dir" value="$(arg bag_dir)"/>
  </include>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find trajectory_tracking)/rviz/tracking.rviz"/>

  <!-- an unknown name:=value on the command line ends the launch (roslaunch alone ignores it):
       scripts/check_launch_args, docs/README_graph.md ("Launch arguments") -->
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_sim" required="true"
        args="--node $(dirname)/sim.launch"/>
</launch>
