<?xml version="1.0"?>
<!--
  multi.launch: several simulated robots in one graph (1 to 4, robots:=N), one clock and ONE
  simulated motion capture for all. Robot I runs in the namespace tb3_I (launch/robot.launch:
  robot_sim, link, executor), tracks trajectory_I and starts at its first point (+ start_dx,
  start_dy): the default trajectories start at least 0.5 m apart. mocap_sim publishes the bodies
  of every robot, /vrpn_client_node/tb3_I/zb/pose and zc/pose; the frames are tf_prefix-style
  (tb3_I/odom, tb3_I/base_footprint, tb3_I/base_link, tb3_I/zb, tb3_I/zc under world), so RViz
  shows every robot. The simulation has no contact: the default paths cross (keep them apart on
  a real floor). Each executor prints its summary and exits at its trajectory's end; the launch
  ends when the last one has (wait_nodes; executor_required:=true: the first executor to exit
  ends it; end_with_executors:=false: it runs until Ctrl-C).

    roslaunch trajectory_tracking multi.launch                          # 3 robots
    roslaunch trajectory_tracking multi.launch robots:=2 trajectory_1:=traffic_circle_tb3 rviz:=true
  Argument meanings: launch/sim.launch (the same names); docs/README_graph.md ("multi.launch").
-->
<launch>
  <arg name="robots" default="3" doc="number of robots, 1 to 4 (namespaces tb3_0 ... tb3_3)"/>
  <arg name="trajectory_0" default="circle_tb3" doc="robot tb3_0's trajectory (shipped name or CSV path)"/>
  <arg name="trajectory_1" default="figure_eight_tb3" doc="robot tb3_1's trajectory"/>
  <arg name="trajectory_2" default="lane_change_tb3" doc="robot tb3_2's trajectory"/>
  <arg name="trajectory_3" default="city_street_tb3" doc="robot tb3_3's trajectory"/>
  <arg name="controller" default="robust" doc="every executor's controller, a registry name"/>
  <arg name="heading_source" default="orientation" doc="orientation | two_points | estimate"/>
  <arg name="estimator" default="" doc="empty: the heading source alone; or a pose estimator"/>
  <arg name="pose_timeout" default="" doc="executor watchdog [s]; empty: as sim.launch"/>
  <arg name="output_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="run outputs: robot tb3_I's in OUTPUT_DIR/tb3_I (default: $ROS_HOME/trajectory_tracking); empty: none"/>
  <arg name="start_dx" default="0.05" doc="every robot's base-point start offset along x [m]"/>
  <arg name="start_dy" default="0.0" doc="every robot's base-point start offset along y [m]"/>
  <arg name="start_dtheta" default="0.0" doc="heading offset from the trajectory's initial direction [rad]"/>
  <arg name="noise_v" default="0.01" doc="actuation noise bound on v [m/s]"/>
  <arg name="noise_w" default="0.05" doc="actuation noise bound on w [rad/s]"/>
  <arg name="noise_model" default="smooth" doc="smooth | uniform"/>
  <arg name="model" default="kinematic" doc="every robot_sim's robot: kinematic | burger (calibrated actuation, config/burger_model.yaml)"/>
  <arg name="seed" default="0" doc="robot tb3_I's noise seed is seed + 10 I (its link's + 2); mocap: seed + 1"/>
  <arg name="mocap_noise" default="0.0005" doc="mocap position noise (std dev per axis) [m]"/>
  <arg name="mocap_rate" default="10.0" doc="mocap rate [Hz]"/>
  <arg name="delay" default="0.0" doc="link delay [s] (every robot's link)"/>
  <arg name="jitter" default="0.0" doc="link jitter [s]"/>
  <arg name="drop" default="0.0" doc="link drop probability"/>
  <arg name="link_mode" default="auto" doc="auto | stream | on_request"/>
  <arg name="record" default="false" doc="record one bag of every robot in bag_dir (launch/record.launch)"/>
  <arg name="bag_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="directory of the bags when record:=true"/>
  <arg name="base_link_tf" default="true" doc="publish the static TFs tb3_I/base_footprint -> tb3_I/base_link"/>
  <arg name="rviz" default="false" doc="start RViz with rviz/multi.rviz (fixed frame world: every robot's markers, mocap body and frames)"/>
  <arg name="executor" default="true" doc="start the executors (false: bring your own)"/>
  <arg name="executor_required" default="false" doc="true: the first executor to exit ends the launch"/>
  <arg name="end_with_executors" default="true" doc="the launch ends when every executor has exited (wait_nodes); false: it runs until Ctrl-C"/>
  <arg name="executor_extra" default="{}" doc="YAML dict of extra private params of every executor"/>
  <arg name="robot_sim_extra" default="{}" doc="YAML dict of extra private params of every robot_sim"/>
  <arg name="mocap_sim_extra" default="{}" doc="YAML dict of extra mocap_sim private params"/>
  <arg name="link_extra" default="{}" doc="YAML dict of extra private params of every link"/>
  <arg name="output" default="screen" doc="node output: screen | log"/>
  <!-- the hand-drawn planner (docs/README_planner.md) driving one of the robots -->
  <arg name="planner_robot" default="-1" doc="-1: no planner; I: the planner window drives robot tb3_I (its executor waits for the drawn trajectory, fixed gains k 1, m 0.05; the planner's exit ends the launch)"/>
  <arg name="planner_args" default="" doc="extra planner command-line arguments, e.g. --screenshot /tmp/p.png"/>
  <!-- derived values; robots outside 1..4 stop the launch naming the rule -->
  <arg name="_robots" value="$(eval int(arg('robots')) if 1 &lt;= int(arg('robots')) &lt;= 4 else arg('robots_must_be_1_to_4'))"/>
  <arg name="_namespaces" value="$(eval ' '.join('tb3_%d' % i for i in range(int(arg('_robots')))))"/>
  <arg name="_mocap_seed" value="$(eval int(arg('seed')) + 1)"/>
  <arg name="_planner_extra" value="{trajectory: &quot;&quot;, exit_on_finish: false, start_on: receipt, k: 1.0, m: 0.05}"/>

  <node pkg="trajectory_tracking" type="mocap_sim" name="mocap_sim" output="$(arg output)">
    <rosparam command="load" file="$(find trajectory_tracking)/config/mocap_sim.yaml"/>
    <rosparam subst_value="true">
      position_noise_m: $(arg mocap_noise)
      rate_hz: $(arg mocap_rate)
      seed: $(arg _mocap_seed)
      robot_namespaces: "$(arg _namespaces)"
    </rosparam>
    <rosparam subst_value="true">$(arg mocap_sim_extra)</rosparam>
  </node>

  <group if="$(eval int(arg('_robots')) > 0)" ns="tb3_0">
    <include file="$(find trajectory_tracking)/launch/robot.launch">
      <arg name="ns" value="tb3_0"/>
      <arg name="trajectory" value="$(arg trajectory_0)"/>
      <arg name="seed" value="$(eval int(arg('seed')) + 0)"/>
      <arg name="output_dir" value="$(eval arg('output_dir') + '/tb3_0' if arg('output_dir') else '')"/>
      <arg name="executor_trajectory" value="$(eval '' if int(arg('planner_robot')) == 0 else arg('trajectory_0'))"/>
      <arg name="executor_extra" value="$(eval arg('_planner_extra') if int(arg('planner_robot')) == 0 else arg('executor_extra'))"/>
      <arg name="controller" value="$(arg controller)"/>
      <arg name="heading_source" value="$(arg heading_source)"/>
      <arg name="estimator" value="$(arg estimator)"/>
      <arg name="pose_timeout" value="$(arg pose_timeout)"/>
      <arg name="start_dx" value="$(arg start_dx)"/>
      <arg name="start_dy" value="$(arg start_dy)"/>
      <arg name="start_dtheta" value="$(arg start_dtheta)"/>
      <arg name="noise_v" value="$(arg noise_v)"/>
      <arg name="noise_w" value="$(arg noise_w)"/>
      <arg name="noise_model" value="$(arg noise_model)"/>
      <arg name="model" value="$(arg model)"/>
      <arg name="mocap_rate" value="$(arg mocap_rate)"/>
      <arg name="delay" value="$(arg delay)"/>
      <arg name="jitter" value="$(arg jitter)"/>
      <arg name="drop" value="$(arg drop)"/>
      <arg name="link_mode" value="$(arg link_mode)"/>
      <arg name="record" value="$(arg record)"/>
      <arg name="base_link_tf" value="$(arg base_link_tf)"/>
      <arg name="executor" value="$(arg executor)"/>
      <arg name="executor_required" value="$(arg executor_required)"/>
      <arg name="robot_sim_extra" value="$(arg robot_sim_extra)"/>
      <arg name="link_extra" value="$(arg link_extra)"/>
      <arg name="output" value="$(arg output)"/>
    </include>
  </group>

  <group if="$(eval int(arg('_robots')) > 1)" ns="tb3_1">
    <include file="$(find trajectory_tracking)/launch/robot.launch">
      <arg name="ns" value="tb3_1"/>
      <arg name="trajectory" value="$(arg trajectory_1)"/>
      <arg name="seed" value="$(eval int(arg('seed')) + 10)"/>
      <arg name="output_dir" value="$(eval arg('output_dir') + '/tb3_1' if arg('output_dir') else '')"/>
      <arg name="executor_trajectory" value="$(eval '' if int(arg('planner_robot')) == 1 else arg('trajectory_1'))"/>
      <arg name="executor_extra" value="$(eval arg('_planner_extra') if int(arg('planner_robot')) == 1 else arg('executor_extra'))"/>
      <arg name="controller" value="$(arg controller)"/>
      <arg name="heading_source" value="$(arg heading_source)"/>
      <arg name="estimator" value="$(arg estimator)"/>
      <arg name="pose_timeout" value="$(arg pose_timeout)"/>
      <arg name="start_dx" value="$(arg start_dx)"/>
      <arg name="start_dy" value="$(arg start_dy)"/>
      <arg name="start_dtheta" value="$(arg start_dtheta)"/>
      <arg name="noise_v" value="$(arg noise_v)"/>
      <arg name="noise_w" value="$(arg noise_w)"/>
      <arg name="noise_model" value="$(arg noise_model)"/>
      <arg name="model" value="$(arg model)"/>
      <arg name="mocap_rate" value="$(arg mocap_rate)"/>
      <arg name="delay" value="$(arg delay)"/>
      <arg name="jitter" value="$(arg jitter)"/>
      <arg name="drop" value="$(arg drop)"/>
      <arg name="link_mode" value="$(arg link_mode)"/>
      <arg name="record" value="$(arg record)"/>
      <arg name="base_link_tf" value="$(arg base_link_tf)"/>
      <arg name="executor" value="$(arg executor)"/>
      <arg name="executor_required" value="$(arg executor_required)"/>
      <arg name="robot_sim_extra" value="$(arg robot_sim_extra)"/>
      <arg name="link_extra" value="$(arg link_extra)"/>
      <arg name="output" value="$(arg output)"/>
    </include>
  </group>

  <group if="$(eval int(arg('_robots')) > 2)" ns="tb3_2">
    <include file="$(find trajectory_tracking)/launch/robot.launch">
      <arg name="ns" value="tb3_2"/>
      <arg name="trajectory" value="$(arg trajectory_2)"/>
      <arg name="seed" value="$(eval int(arg('seed')) + 20)"/>
      <arg name="output_dir" value="$(eval arg('output_dir') + '/tb3_2' if arg('output_dir') else '')"/>
      <arg name="executor_trajectory" value="$(eval '' if int(arg('planner_robot')) == 2 else arg('trajectory_2'))"/>
      <arg name="executor_extra" value="$(eval arg('_planner_extra') if int(arg('planner_robot')) == 2 else arg('executor_extra'))"/>
      <arg name="controller" value="$(arg controller)"/>
      <arg name="heading_source" value="$(arg heading_source)"/>
      <arg name="estimator" value="$(arg estimator)"/>
      <arg name="pose_timeout" value="$(arg pose_timeout)"/>
      <arg name="start_dx" value="$(arg start_dx)"/>
      <arg name="start_dy" value="$(arg start_dy)"/>
      <arg name="start_dtheta" value="$(arg start_dtheta)"/>
      <arg name="noise_v" value="$(arg noise_v)"/>
      <arg name="noise_w" value="$(arg noise_w)"/>
      <arg name="noise_model" value="$(arg noise_model)"/>
      <arg name="model" value="$(arg model)"/>
      <arg name="mocap_rate" value="$(arg mocap_rate)"/>
      <arg name="delay" value="$(arg delay)"/>
      <arg name="jitter" value="$(arg jitter)"/>
      <arg name="drop" value="$(arg drop)"/>
      <arg name="link_mode" value="$(arg link_mode)"/>
      <arg name="record" value="$(arg record)"/>
      <arg name="base_link_tf" value="$(arg base_link_tf)"/>
      <arg name="executor" value="$(arg executor)"/>
      <arg name="executor_required" value="$(arg executor_required)"/>
      <arg name="robot_sim_extra" value="$(arg robot_sim_extra)"/>
      <arg name="link_extra" value="$(arg link_extra)"/>
      <arg name="output" value="$(arg output)"/>
    </include>
  </group>

  <group if="$(eval int(arg('_robots')) > 3)" ns="tb3_3">
    <include file="$(find trajectory_tracking)/launch/robot.launch">
      <arg name="ns" value="tb3_3"/>
      <arg name="trajectory" value="$(arg trajectory_3)"/>
      <arg name="seed" value="$(eval int(arg('seed')) + 30)"/>
      <arg name="output_dir" value="$(eval arg('output_dir') + '/tb3_3' if arg('output_dir') else '')"/>
      <arg name="executor_trajectory" value="$(eval '' if int(arg('planner_robot')) == 3 else arg('trajectory_3'))"/>
      <arg name="executor_extra" value="$(eval arg('_planner_extra') if int(arg('planner_robot')) == 3 else arg('executor_extra'))"/>
      <arg name="controller" value="$(arg controller)"/>
      <arg name="heading_source" value="$(arg heading_source)"/>
      <arg name="estimator" value="$(arg estimator)"/>
      <arg name="pose_timeout" value="$(arg pose_timeout)"/>
      <arg name="start_dx" value="$(arg start_dx)"/>
      <arg name="start_dy" value="$(arg start_dy)"/>
      <arg name="start_dtheta" value="$(arg start_dtheta)"/>
      <arg name="noise_v" value="$(arg noise_v)"/>
      <arg name="noise_w" value="$(arg noise_w)"/>
      <arg name="noise_model" value="$(arg noise_model)"/>
      <arg name="model" value="$(arg model)"/>
      <arg name="mocap_rate" value="$(arg mocap_rate)"/>
      <arg name="delay" value="$(arg delay)"/>
      <arg name="jitter" value="$(arg jitter)"/>
      <arg name="drop" value="$(arg drop)"/>
      <arg name="link_mode" value="$(arg link_mode)"/>
      <arg name="record" value="$(arg record)"/>
      <arg name="base_link_tf" value="$(arg base_link_tf)"/>
      <arg name="executor" value="$(arg executor)"/>
      <arg name="executor_required" value="$(arg executor_required)"/>
      <arg name="robot_sim_extra" value="$(arg robot_sim_extra)"/>
      <arg name="link_extra" value="$(arg link_extra)"/>
      <arg name="output" value="$(arg output)"/>
    </include>
  </group>

  <!-- Recording (launch/record.launch): one bag, every robot's topics (robots:=N namespaces) -->
  <include if="$(arg record)" file="$(find trajectory_tracking)/launch/record.launch">
    <arg name="sim" value="true"/>
    <arg name="bag_dir" value="$(arg bag_dir)"/>
    <arg name="prefix" value="multi"/>
    <arg name="robot_namespaces" value="$(arg _namespaces)"/>
  </include>

  <!-- the executors are not required (the first to finish must not stop the others): this
       required node ends the launch once all of them have exited -->
  <node if="$(eval arg('executor') and arg('end_with_executors') and not arg('executor_required'))"
        pkg="trajectory_tracking" type="wait_nodes" name="wait_executors" required="true" output="$(arg output)">
    <rosparam command="load" file="$(find trajectory_tracking)/config/wait_nodes.yaml"/>
    <param name="nodes" value="$(eval ' '.join('/tb3_%d/executor' % i for i in range(int(arg('_robots')))))"/>
  </node>

  <!-- nice: the window yields the CPU to the executors' 120 Hz loops -->
  <node if="$(eval int(arg('planner_robot')) &gt;= 0)" pkg="trajectory_tracking" type="planner" name="planner"
        required="true" output="screen" args="$(arg planner_args)" launch-prefix="nice -n 10">
    <rosparam command="load" file="$(find trajectory_tracking)/config/planner.yaml"/>
    <param name="robot_ns" value="tb3_$(arg planner_robot)"/>
    <param name="arena_width_m" value="2.0"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find trajectory_tracking)/rviz/multi.rviz"/>

  <!-- an unknown name:=value on the command line ends the launch (roslaunch alone ignores it):
       scripts/check_launch_args, docs/README_graph.md ("Launch arguments") -->
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_multi" required="true"
        args="--node $(dirname)/multi.launch"/>
</launch>
