<?xml version="1.0"?>
<!--
  record.launch: rosbag record of a run, included by sim.launch and hardware.launch when
  record:=true (it can also be started alone next to a running graph):

    roslaunch trajectory_tracking sim.launch record:=true
    roslaunch trajectory_tracking record.launch sim:=false prefix:=lab_run   # next to hardware.launch

  The bag is BAG_DIR/PREFIX_YYYY-MM-DD-HH-MM-SS.bag (rosbag's own -o naming: date and time of
  the start); the line "record: writing <path>" states the exact file before recording starts
  (rosbag writes <path>.active while recording and renames it when the launch ends).

  Recorded: cmd_vel; the raw motion capture (/vrpn_client_node/zb/pose, zc/pose) and what the
  link delivered (link/zb/pose, link/zc/pose); link/request, link/transmissions; the executor's
  reference, status (typed) and status_json (the whole dictionary), tick (one stamped Header per
  command: the replay's tick times) and markers;
  the planner's trajectory; the whole TF tree, /tf and /tf_static (world -> odom, base_footprint ->
  base_link: static; odom -> base_footprint, world -> zb, world -> zc: /tf; docs/README_graph.md),
  so that a replay has every frame; in simulation (sim:=true) the ground truth odom. `report BAG`
  reads it without ROS.

  Several robots (multi.launch: robot_namespaces:="tb3_0 tb3_1 ..."): the same topics of every
  robot, under its namespace (/tb3_0/cmd_vel, /tb3_0/link/zb/pose, /tb3_0/executor/status, ...,
  /vrpn_client_node/tb3_0/zb/pose, /tb3_0/odom), in one bag; `report BAG` writes one section per
  robot.

  BAG_DIR defaults to $ROS_HOME/trajectory_tracking (~/.ros/trajectory_tracking when ROS_HOME is
  unset), like roslaunch's own logs; every launch that includes this one forwards its bag_dir.
-->
<launch>
  <arg name="bag_dir" default="$(eval (optenv('ROS_HOME', '') or env('HOME') + '/.ros') + '/trajectory_tracking')" doc="directory of the bags (created; default: $ROS_HOME/trajectory_tracking, ROS_HOME defaulting to ~/.ros)"/>
  <arg name="prefix" default="run" doc="file name prefix; rosbag appends _YYYY-MM-DD-HH-MM-SS.bag"/>
  <arg name="sim" default="true" doc="also record the simulator's ground truth (odom)"/>
  <arg name="markers" default="true" doc="also record executor/markers (for RViz on replay)"/>
  <arg name="extra_topics" default="" doc="more topics, space separated"/>
  <arg name="chunksize" default="32" doc="rosbag record --chunksize [KB]: bounds what a kill -9 of the recorder loses (the chunk not yet written: at most about 0.3 s of a simulated run at 32 KB, measured; 768, rosbag's default, lost 1.7-2.8 s; see docs/README_bags.md)"/>
  <arg name="robot_namespaces" default="" doc="several robots (multi.launch): their namespaces, space separated; empty: one robot, the topics at the root"/>
  <arg name="record_args" default="" doc="more rosbag record options, e.g. --bz2 or --duration=20 (not --lz4: Debian's recorder wrote unreadable multi-chunk LZ4 bags here)"/>

  <arg name="_sim_topics" value="$(eval '/odom' if arg('sim') else '')"/>
  <arg name="_marker_topics" value="$(eval '/executor/markers' if arg('markers') else '')"/>
  <!-- one robot's topics, relative (under its namespace with robot_namespaces) -->
  <arg name="_robot_topics" value="cmd_vel link/zb/pose link/zc/pose link/request link/transmissions executor/reference executor/status executor/status_json executor/tick executor/run_control trajectory executor/tuning/parameter_updates"/>
  <arg name="_topics" value="$(eval ' '.join(['/vrpn_client_node/zb/pose', '/vrpn_client_node/zc/pose'] + ['/' + t for t in arg('_robot_topics').split()]) + ' ' + arg('_sim_topics') + ' ' + arg('_marker_topics') if not arg('robot_namespaces') else (lambda names, rel, sim, markers: ' '.join(['/vrpn_client_node/%s/%s/pose' % (n, b) for n in names for b in ('zb', 'zc')] + ['/%s/%s' % (n, t) for n in names for t in rel + (['odom'] if sim else []) + (['executor/markers'] if markers else [])]))(str(arg('robot_namespaces')).split(), arg('_robot_topics').split(), arg('sim'), arg('markers')))"/>

  <!-- The launch-prefix creates the directory, names the file as `rosbag record -o` would,
       prints it, then runs rosbag record (the node's command line, "$@") with -O on exactly
       that file. bash gets: $0 = bag_dir, $1 = prefix, then the node's command line. -->
  <node pkg="rosbag" type="record" name="$(anon record)" output="screen"
        launch-prefix="bash -c 'mkdir -p &quot;$0&quot; &amp;&amp; f=&quot;$0/$1_`date +%Y-%m-%d-%H-%M-%S`.bag&quot; &amp;&amp; echo &quot;record: writing $f&quot; &amp;&amp; shift &amp;&amp; exec &quot;$@&quot; -O &quot;$f&quot;' &quot;$(arg bag_dir)&quot; &quot;$(arg prefix)&quot;"
        args="--chunksize=$(arg chunksize) $(arg record_args) $(arg _topics) /diagnostics /tf /tf_static $(arg extra_topics)"/>

  <!-- an unknown name:=value on the command line ends the launch (roslaunch alone ignores it):
       scripts/check_launch_args, docs/README_graph.md ("Launch arguments") -->
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_record" required="true"
        args="--node $(dirname)/record.launch"/>
</launch>
