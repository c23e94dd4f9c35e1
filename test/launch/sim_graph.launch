<?xml version="1.0"?>
<!--
  sim_graph.launch: the shared rostest launch, the whole simulated graph (robot_sim, mocap_sim,
  link, executor). MINIMAL VERSION written by the executor's owner so that the executor's
  rostests could run before the graph owner's version landed; the graph owner replaces it
  (keep these argument names, or update test/rostest/{convergence,intermittent,limits,bad_input}.test).
  Executor private parameters beyond these arguments are set by the .test files with
  <param name="/executor/NAME"> after the include.
-->
<launch>
  <arg name="trajectory" default="circle_tb3"/>
  <arg name="mode" default="closed_loop"/>
  <arg name="heading_source" default="orientation"/>
  <arg name="pose_timeout" default="0.5"/>
  <arg name="output_dir" default=""/>
  <arg name="start_dx" default="0.05"/>
  <arg name="start_dy" default="0.0"/>
  <arg name="start_dtheta" default="0.0"/>
  <arg name="delay" default="0.0"/>
  <arg name="output" default="log"/>
  <include file="$(find trajectory_tracking)/launch/sim.launch">
    <arg name="trajectory" value="$(arg trajectory)"/>
    <arg name="mode" value="$(arg mode)"/>
    <arg name="heading_source" value="$(arg heading_source)"/>
    <arg name="pose_timeout" value="$(arg pose_timeout)"/>
    <arg name="output_dir" value="$(arg output_dir)"/>
    <arg name="start_dx" value="$(arg start_dx)"/>
    <arg name="start_dy" value="$(arg start_dy)"/>
    <arg name="start_dtheta" value="$(arg start_dtheta)"/>
    <arg name="delay" value="$(arg delay)"/>
    <arg name="output" value="$(arg output)"/>
  </include>
</launch>
