<?xml version="1.0"?>
<!--
  hardware.launch: a real TurtleBot3 Burger tracked by OptiTrack. No simulator.

    OptiTrack/Motive (VRPN) -> vrpn_client_ros -> link -> executor (cmd_vel) -> TurtleBot3

  On the robot (same ROS master as this PC): roslaunch turtlebot3_bringup turtlebot3_robot.launch
  On this PC:  roslaunch trajectory_tracking hardware.launch server:=192.168.1.10 trajectory:=circle_tb3
  Motive: stream over VRPN (port 3883) two rigid bodies named $(arg base_body) (marker set centred
  on the base point, l = 0.0476 m ahead of the wheel axle centre, oriented along the robot) and
  $(arg centroid_body) (on the centroid; needed by heading_source:=two_points).

  check_hardware runs first (required): if vrpn_client_ros is not installed, the server is
  missing or the controller measures no position (open_loop), it prints what to do and the launch stops. If
  vrpn_client_ros runs on another machine of the same master, pass vrpn:=false.
  The executor's exit at the end of the trajectory ends the launch (it publishes zero first).
-->
<launch>
  <arg name="server" default="" doc="VRPN server (Motive host name or IP); required when vrpn is true"/>
  <arg name="vrpn_port" default="3883" doc="VRPN port"/>
  <arg name="vrpn" default="true" doc="start vrpn_client_ros here (false: it runs elsewhere)"/>
  <arg name="base_body" default="zb" doc="Motive rigid body at the base point"/>
  <arg name="centroid_body" default="zc" doc="Motive rigid body at the centroid"/>
  <arg name="trajectory" default="circle_tb3" doc="shipped trajectory name or CSV path"/>
  <arg name="controller" default="robust" doc="the executor's controller, a registry name (config/executor.yaml lists them; open_loop is refused)"/>
  <arg name="heading_source" default="orientation" doc="orientation | two_points | estimate"/>
  <arg name="estimator" default="" doc="empty: the heading source alone; or a pose estimator (orientation | two_points | estimate | ekf)"/>
  <arg name="pose_timeout" default="" doc="no fresh pose for this long -> zero velocity [s]; empty: config/executor.yaml's pose_timeout_s"/>
  <arg name="assumed_delay" default="0.15" doc="executor's worst pose age for its guarantees [s] (network + 10 Hz)"/>
  <arg name="delay" default="0.0" doc="extra delay added by the link, on top of the real network [s]"/>
  <arg name="jitter" default="0.0" doc="extra link jitter [s]"/>
  <arg name="drop" default="0.0" doc="extra link drop probability"/>
  <arg name="link_mode" default="auto"
       doc="auto | stream | on_request; auto: the link asks the registry what the controller needs"/>
  <arg name="cmd_vel_topic" default="/cmd_vel" doc="where the robot listens (e.g. /tb3_0/cmd_vel)"/>
  <arg name="output_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking/hardware')" doc="executor's run outputs (default: $ROS_HOME/trajectory_tracking/hardware, ROS_HOME defaulting to ~/.ros)"/>
  <arg name="executor_extra" default="{}" doc="YAML dict of extra executor private params, e.g. {k: 1.0}"/>
  <arg name="record" default="false" doc="record a bag in bag_dir (launch/record.launch)"/>
  <arg name="bag_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="directory of the bags when record:=true (default: $ROS_HOME/trajectory_tracking, ROS_HOME defaulting to ~/.ros)"/>
  <arg name="base_link_tf" default="true" doc="publish the static TF base_footprint -> base_link (z 0.010 m, as turtlebot3_description's Burger); false when turtlebot3_bringup's robot_state_publisher (turtlebot3_remote.launch) already publishes it"/>
  <arg name="rviz" default="false" doc="start RViz with rviz/tracking.rviz"/>
  <arg name="_assumed_delay" value="$(eval float(arg('assumed_delay')) + float(arg('delay')) + float(arg('jitter')))"/>

  <!-- set (to its default): otherwise every rospy log call asks the master for it (rospy caches
       only a parameter that exists), and a node cut off from the master (the robot's or the mocap
       machine's) freezes in its first log line until TCP gives up (docs/README_lab.md) -->
  <param name="/rosout_disable_topics_generation" value="false"/>

  <node pkg="trajectory_tracking" type="check_hardware" name="check_hardware" required="true" output="screen">
    <rosparam command="load" file="$(find trajectory_tracking)/config/check_hardware.yaml"/>
    <param name="vrpn" value="$(arg vrpn)"/>
    <param name="server" value="$(arg server)"/>
    <param name="controller" value="$(arg controller)"/>
  </node>

  <!-- vrpn_client_ros: /vrpn_client_node/<body>/pose (geometry_msgs/PoseStamped, frame world) -->
  <node if="$(arg vrpn)" pkg="vrpn_client_ros" type="vrpn_client_node" name="vrpn_client_node" output="screen">
    <rosparam subst_value="true">
      server: "$(arg server)"
      port: $(arg vrpn_port)
      update_frequency: 100.0
      frame_id: world
      use_server_time: false
      broadcast_tf: true
      refresh_tracker_frequency: 1.0
    </rosparam>
  </node>

  <node pkg="trajectory_tracking" type="link" name="link" output="screen">
    <rosparam command="load" file="$(find trajectory_tracking)/config/link.yaml"/>
    <param name="mode" value="$(arg link_mode)"/>
    <param name="controller" value="$(arg controller)"/>
    <param name="delay_s" value="$(arg delay)"/>
    <param name="jitter_s" value="$(arg jitter)"/>
    <param name="drop_probability" value="$(arg drop)"/>
    <param name="zb_topic" value="/vrpn_client_node/$(arg base_body)/pose"/>
    <param name="zc_topic" value="/vrpn_client_node/$(arg centroid_body)/pose"/>
  </node>

  <node pkg="trajectory_tracking" type="executor" name="executor" required="true" output="screen">
    <rosparam command="load" file="$(find trajectory_tracking)/config/burger.yaml"/>
    <rosparam command="load" file="$(find trajectory_tracking)/config/executor.yaml"/>
    <rosparam subst_value="true">
      trajectory: "$(arg trajectory)"
      controller: "$(arg controller)"
      heading_source: "$(arg heading_source)"
      estimator: "$(arg estimator)"
      output_dir: "$(arg output_dir)"
      delay_s: $(arg _assumed_delay)
    </rosparam>
    <rosparam if="$(eval arg('pose_timeout') != '')" subst_value="true">pose_timeout_s: $(arg pose_timeout)</rosparam>
    <rosparam subst_value="true">$(arg executor_extra)</rosparam>
    <remap from="cmd_vel" to="$(arg cmd_vel_topic)"/>
  </node>

  <!-- REP 105 body frame, as turtlebot3_description's Burger URDF (base_joint: base_link 10 mm
       above base_footprint). The robot's turtlebot3_core publishes odom -> base_footprint;
       vrpn_client_ros (broadcast_tf) world -> zb, world -> zc; nothing joins world and odom. -->
  <node if="$(arg base_link_tf)" pkg="tf2_ros" type="static_transform_publisher" name="base_link_tf"
        args="0 0 0.010 0 0 0 base_footprint base_link"/>

  <!-- Recording (launch/record.launch): BAG_DIR/hardware_YYYY-MM-DD-HH-MM-SS.bag -->
  <include if="$(arg record)" file="$(find trajectory_tracking)/launch/record.launch">
    <arg name="sim" value="false"/>
    <arg name="bag_dir" value="$(arg bag_dir)"/>
    <arg name="prefix" value="hardware"/>
    <arg name="extra_topics" value="$(arg cmd_vel_topic) /vrpn_client_node/$(arg base_body)/pose /vrpn_client_node/$(arg centroid_body)/pose"/>
  </include>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find trajectory_tracking)/rviz/tracking.rviz"/>

  <!-- an unknown name:=value on the command line ends the launch (roslaunch alone ignores it):
       scripts/check_launch_args, docs/README_graph.md ("Launch arguments") -->
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_hardware" required="true"
        args="--node $(dirname)/hardware.launch"/>
</launch>
