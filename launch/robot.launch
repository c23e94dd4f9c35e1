<?xml version="1.0"?>
<!--
  robot.launch: ONE simulated robot's nodes, written once for launch/sim.launch and
  launch/multi.launch: robot_sim, link, executor and the static TF base_footprint -> base_link
  (the motion capture, mocap_sim, and the clock are the including launch's).
  ns empty (sim.launch includes it so): the single-robot graph, every name unprefixed
  (/robot_sim, /cmd_vel, odom, base_footprint, the bodies /vrpn_client_node/zb/pose and zc/pose).
  ns tb3_I (multi.launch wraps each include in <group ns="tb3_I">): relative topics under the
  namespace (/tb3_0/cmd_vel, /tb3_0/odom, /tb3_0/link/zb/pose, /tb3_0/executor/status, ...), the
  robot's frames tf_prefix-style (tb3_0/odom, tb3_0/base_footprint, tb3_0/base_link), the link
  reading this robot's bodies /vrpn_client_node/tb3_0/zb/pose and zc/pose.
  Argument meanings: launch/sim.launch (the same names); docs/README_graph.md ("multi.launch").
-->
<launch>
  <arg name="ns" default="" doc="the robot's namespace (tb3_0, ...): its frame names and mocap bodies; empty (default): unprefixed, as sim.launch includes it"/>
  <arg name="trajectory" default="circle_tb3" doc="shipped trajectory name or CSV path (the robot starts at its first point)"/>
  <arg name="executor_trajectory" default="$(arg trajectory)" doc="the executor's trajectory (empty: it waits for one on trajectory, the planner's)"/>
  <arg name="controller" default="robust" doc="the executor's controller, a registry name"/>
  <arg name="heading_source" default="orientation" doc="orientation | two_points | estimate"/>
  <arg name="estimator" default="" doc="empty: the heading source alone; or a pose estimator"/>
  <arg name="pose_timeout" default="" doc="executor watchdog [s]; empty: as sim.launch"/>
  <arg name="output_dir" default="" doc="executor's run summary / figure directory"/>
  <arg name="start_dx" default="0.05" doc="base-point start offset along x [m]"/>
  <arg name="start_dy" default="0.0" doc="base-point start offset along y [m]"/>
  <arg name="start_dtheta" default="0.0" doc="heading offset from the trajectory's initial direction [rad]"/>
  <arg name="noise_v" default="0.01" doc="actuation noise bound on v [m/s]"/>
  <arg name="noise_w" default="0.05" doc="actuation noise bound on w [rad/s]"/>
  <arg name="noise_model" default="smooth" doc="smooth | uniform"/>
  <arg name="model" default="kinematic" doc="robot_sim's robot: kinematic | burger (config/burger_model.yaml)"/>
  <arg name="seed" default="0" doc="seed of the robot's noise (link seed+2)"/>
  <arg name="mocap_rate" default="10.0" doc="the shared mocap's rate [Hz] (the executor's assumed delay)"/>
  <arg name="delay" default="0.0" doc="link delay [s]"/>
  <arg name="jitter" default="0.0" doc="link jitter [s]"/>
  <arg name="drop" default="0.0" doc="link drop probability"/>
  <arg name="link_mode" default="auto" doc="auto | stream | on_request"/>
  <arg name="record" default="false" doc="the executor waits for the recorder (multi.launch's record:=true)"/>
  <arg name="base_link_tf" default="true" doc="publish the static TF NS/base_footprint -> NS/base_link"/>
  <arg name="executor" default="true" doc="start the executor (false: bring your own)"/>
  <!-- false: the node runs on another machine of the same master (launch/lab/*.launch) -->
  <arg name="robot_sim" default="true" doc="start robot_sim (false: it runs elsewhere)"/>
  <arg name="link" default="true" doc="start the link (false: it runs elsewhere)"/>
  <arg name="check_args" default="true" doc="check robot.launch's own command line (false: the including launch checks its own)"/>
  <arg name="executor_required" default="true" doc="the run ends when this executor exits"/>
  <arg name="executor_extra" default="{}" doc="YAML dict of extra executor private params"/>
  <arg name="robot_sim_extra" default="{}" doc="YAML dict of extra robot_sim private params"/>
  <arg name="link_extra" default="{}" doc="YAML dict of extra link private params"/>
  <arg name="output" default="screen" doc="node output: screen | log"/>
  <!-- derived values ($(eval) must be a whole attribute, so they are computed here) -->
  <arg name="_prefix" value="$(eval arg('ns') + '/' if arg('ns') else '')"/>
  <arg name="_link_seed" value="$(eval int(arg('seed')) + 2)"/>
  <arg name="_assumed_delay" value="$(eval float(arg('delay')) + float(arg('jitter')) + 1.0 / float(arg('mocap_rate')) + 0.02)"/>
  <!-- pose_timeout_s must exceed delay_s (the executor refuses it otherwise): unless given, it is
       executor.yaml's 0.5 s, or delay_s + 0.25 s when that is larger (a long link delay) -->
  <arg name="_pose_timeout" value="$(eval arg('pose_timeout') if arg('pose_timeout') != '' else ('' if float(arg('_assumed_delay')) + 0.25 &lt;= 0.5 else '%.3f' % (float(arg('_assumed_delay')) + 0.25)))"/>
  <arg name="_assumed_noise_v" value="$(eval max(float(arg('noise_v')), 0.01))"/>
  <arg name="_assumed_noise_w" value="$(eval max(float(arg('noise_w')), 0.1))"/>

  <node if="$(arg robot_sim)" pkg="trajectory_tracking" type="robot_sim" name="robot_sim" output="$(arg output)">
    <rosparam command="load" file="$(find trajectory_tracking)/config/robot_sim.yaml"/>
    <rosparam command="load" file="$(find trajectory_tracking)/config/burger_model.yaml"/>
    <!-- arguments as a rosparam block (not <param> tags, which roslaunch applies after every
         <rosparam> of the node): so that the *_extra dict below overrides them -->
    <rosparam subst_value="true">
      initial_pose_from_trajectory: "$(arg trajectory)"
      initial_offset_x_m: $(arg start_dx)
      initial_offset_y_m: $(arg start_dy)
      initial_offset_theta_rad: $(arg start_dtheta)
      noise_v_mps: $(arg noise_v)
      noise_w_radps: $(arg noise_w)
      noise_model: "$(arg noise_model)"
      model: "$(arg model)"
      seed: $(arg seed)
      odom_frame: "$(arg _prefix)odom"
      base_frame: "$(arg _prefix)base_footprint"
    </rosparam>
    <rosparam subst_value="true">$(arg robot_sim_extra)</rosparam>
  </node>

  <node if="$(arg link)" pkg="trajectory_tracking" type="link" name="link" output="$(arg output)">
    <rosparam command="load" file="$(find trajectory_tracking)/config/link.yaml"/>
    <rosparam subst_value="true">
      mode: "$(arg link_mode)"
      controller: "$(arg controller)"
      delay_s: $(arg delay)
      jitter_s: $(arg jitter)
      drop_probability: $(arg drop)
      seed: $(arg _link_seed)
      zb_topic: /vrpn_client_node/$(arg _prefix)zb/pose
      zc_topic: /vrpn_client_node/$(arg _prefix)zc/pose
    </rosparam>
    <rosparam subst_value="true">$(arg link_extra)</rosparam>
  </node>

  <!-- record:=true: the executor starts once the recorder has subscribed this robot's cmd_vel
       (at most 30 s later), so that the bag holds the run from its start (a receipt start on a
       pose the bag lacks cannot be replayed: docs/README_bags.md); bash gets $0 = the label,
       then the node -->
  <arg if="$(arg record)" name="_executor_prefix"
       value="bash -c 'let end=SECONDS+30; while [ $SECONDS -lt $end ]; do rostopic info /$(arg _prefix)cmd_vel 2&gt;/dev/null | sed -n &quot;/Subscribers:/,\$p&quot; | grep -q /record_ &amp;&amp; break; sleep 0.2; done; exec &quot;$@&quot;' wait_for_recorder"/>
  <arg unless="$(arg record)" name="_executor_prefix" value=""/>

  <node if="$(arg executor)" pkg="trajectory_tracking" type="executor" name="executor"
        required="$(arg executor_required)" output="screen" launch-prefix="$(arg _executor_prefix)">
    <rosparam command="load" file="$(find trajectory_tracking)/config/burger.yaml"/>
    <rosparam command="load" file="$(find trajectory_tracking)/config/executor.yaml"/>
    <!-- the executor's assumptions follow the simulated channel and robot: worst pose age
         delay_s = link delay + jitter + one mocap period + 20 ms; noise bounds at least the
         robot's (executor.yaml's values when those are larger) -->
    <rosparam subst_value="true">
      trajectory: "$(arg executor_trajectory)"
      controller: "$(arg controller)"
      heading_source: "$(arg heading_source)"
      estimator: "$(arg estimator)"
      output_dir: "$(arg output_dir)"
      delay_s: $(arg _assumed_delay)
      link_delay_s: $(arg delay)
      noise_v_max_mps: $(arg _assumed_noise_v)
      noise_w_max_radps: $(arg _assumed_noise_w)
    </rosparam>
    <rosparam if="$(eval arg('_pose_timeout') != '')" subst_value="true">pose_timeout_s: $(arg _pose_timeout)</rosparam>
    <rosparam subst_value="true">$(arg executor_extra)</rosparam>
  </node>

  <!-- REP 105 body frame: base_link 10 mm above base_footprint, as turtlebot3_description's
       Burger URDF (robot_sim publishes world -> odom (static) and odom -> base_footprint) -->
  <node if="$(arg base_link_tf)" pkg="tf2_ros" type="static_transform_publisher" name="base_link_tf"
        args="0 0 0.010 0 0 0 $(arg _prefix)base_footprint $(arg _prefix)base_link"/>

  <!-- an unknown name:=value on the command line ends the launch (scripts/check_launch_args) -->
  <node if="$(arg check_args)" pkg="trajectory_tracking" type="check_launch_args" name="check_args_robot" required="true"
        args="--node $(dirname)/robot.launch"/>
</launch>
