<?xml version="1.0"?>
<!--
  sim.launch: the embedded default. Simulated TurtleBot3 Burger (robot_sim), simulated
  OptiTrack (mocap_sim), imperfect link (link) and the executor. The run ends by itself when
  the trajectory ends: the executor is required, exits, and roslaunch shuts the graph down
  (the executor prints the summary).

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
  <!-- derived values ($(eval) must be a whole attribute, so they are computed here) -->
  <arg name="_mocap_seed" value="$(eval int(arg('seed')) + 1)"/>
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
    </rosparam>
    <rosparam subst_value="true">$(arg robot_sim_extra)</rosparam>
  </node>

  <node if="$(arg mocap_sim)" pkg="trajectory_tracking" type="mocap_sim" name="mocap_sim" output="$(arg output)">
    <rosparam command="load" file="$(find trajectory_tracking)/config/mocap_sim.yaml"/>
    <rosparam subst_value="true">
      position_noise_m: $(arg mocap_noise)
      rate_hz: $(arg mocap_rate)
      seed: $(arg _mocap_seed)
    </rosparam>
    <rosparam subst_value="true">$(arg mocap_sim_extra)</rosparam>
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
    </rosparam>
    <rosparam subst_value="true">$(arg link_extra)</rosparam>
  </node>

  <!-- record:=true: the executor starts once the recorder has subscribed cmd_vel (at most 30 s
       later), so that the bag holds the run from its start (a receipt start on a pose the bag
       lacks cannot be replayed: docs/README_bags.md); bash gets $0 = the label, then the node -->
  <arg if="$(arg record)" name="_executor_prefix"
       value="bash -c 'let end=SECONDS+30; while [ $SECONDS -lt $end ]; do rostopic info /cmd_vel 2&gt;/dev/null | sed -n &quot;/Subscribers:/,\$p&quot; | grep -q /record_ &amp;&amp; break; sleep 0.2; done; exec &quot;$@&quot;' wait_for_recorder"/>
  <arg unless="$(arg record)" name="_executor_prefix" value=""/>

  <node if="$(arg executor)" pkg="trajectory_tracking" type="executor" name="executor"
        required="$(arg executor_required)" output="screen" launch-prefix="$(arg _executor_prefix)">
    <rosparam command="load" file="$(find trajectory_tracking)/config/burger.yaml"/>
    <rosparam command="load" file="$(find trajectory_tracking)/config/executor.yaml"/>
    <!-- the executor's assumptions follow the simulated channel and robot: worst pose age
         delay_s = link delay + jitter + one mocap period + 20 ms; noise bounds at least the
         robot's (executor.yaml's values when those are larger) -->
    <rosparam subst_value="true">
      trajectory: "$(arg trajectory)"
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
        args="0 0 0.010 0 0 0 base_footprint base_link"/>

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
