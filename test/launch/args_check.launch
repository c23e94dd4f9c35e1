<?xml version="1.0"?>
<!-- args_check.launch: the launch-argument check alone (test/unit/test_launch_args.py runs it with
     roslaunch): bag_dir is declared, anything else given on the command line ends the launch. -->
<launch>
  <arg name="bag_dir" default="" doc="a declared argument"/>
  <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_args_check" required="true"
        args="--node $(dirname)/args_check.launch"/>
</launch>
