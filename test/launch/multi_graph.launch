<?xml version="1.0"?>
<!--
  multi_graph.launch: the shared rostest launch of several robots: launch/multi.launch (robots:=N
  in namespaces tb3_I, one mocap_sim), with an argument for everything and test-friendly defaults
  (node output to the log, no run outputs, no executor required). A .test includes it as it
  includes sim_graph.launch:

    <include file="$(find trajectory_tracking)/test/launch/multi_graph.launch">
      <arg name="trajectory_0" value="..."/>
    </include>
    <param name="/tb3_0/executor/exit_on_finish" value="false"/>

  Argument meanings and defaults: launch/multi.launch (docs/README_graph.md).
-->
<launch>
  <arg name="robots" default="3"/>
  <arg name="trajectory_0" default="circle_tb3"/>
  <arg name="trajectory_1" default="figure_eight_tb3"/>
  <arg name="trajectory_2" default="lane_change_tb3"/>
  <arg name="trajectory_3" default="city_street_tb3"/>
  <arg name="controller" default="robust"/>
  <arg name="heading_source" default="orientation"/>
  <arg name="pose_timeout" default=""/>
  <arg name="output_dir" default=""/>
  <arg name="start_dx" default="0.05"/>
  <arg name="start_dy" default="0.0"/>
  <arg name="start_dtheta" default="0.0"/>
  <arg name="noise_v" default="0.01"/>
  <arg name="noise_w" default="0.05"/>
  <arg name="noise_model" default="smooth"/>
  <arg name="model" default="kinematic"/>
  <arg name="seed" default="0"/>
  <arg name="mocap_noise" default="0.0005"/>
  <arg name="mocap_rate" default="10.0"/>
  <arg name="delay" default="0.0"/>
  <arg name="jitter" default="0.0"/>
  <arg name="drop" default="0.0"/>
  <arg name="link_mode" default="auto"/>
  <arg name="executor" default="true"/>
  <arg name="executor_required" default="false"/>
  <arg name="executor_extra" default="{}"/>
  <arg name="robot_sim_extra" default="{}"/>
  <arg name="mocap_sim_extra" default="{}"/>
  <arg name="link_extra" default="{}"/>
  <arg name="output" default="log"/>
  <arg name="planner_robot" default="-1"/>
  <arg name="planner_args" default=""/>

  <include file="$(find trajectory_tracking)/launch/multi.launch">
    <arg name="robots" value="$(arg robots)"/>
    <arg name="trajectory_0" value="$(arg trajectory_0)"/>
    <arg name="trajectory_1" value="$(arg trajectory_1)"/>
    <arg name="trajectory_2" value="$(arg trajectory_2)"/>
    <arg name="trajectory_3" value="$(arg trajectory_3)"/>
    <arg name="controller" value="$(arg controller)"/>
    <arg name="heading_source" value="$(arg heading_source)"/>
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
    <arg name="mocap_noise" value="$(arg mocap_noise)"/>
    <arg name="mocap_rate" value="$(arg mocap_rate)"/>
    <arg name="delay" value="$(arg delay)"/>
    <arg name="jitter" value="$(arg jitter)"/>
    <arg name="drop" value="$(arg drop)"/>
    <arg name="link_mode" value="$(arg link_mode)"/>
    <arg name="executor" value="$(arg executor)"/>
    <arg name="executor_required" value="$(arg executor_required)"/>
    <arg name="executor_extra" value="$(arg executor_extra)"/>
    <arg name="robot_sim_extra" value="$(arg robot_sim_extra)"/>
    <arg name="mocap_sim_extra" value="$(arg mocap_sim_extra)"/>
    <arg name="link_extra" value="$(arg link_extra)"/>
    <arg name="output" value="$(arg output)"/>
    <arg name="planner_robot" value="$(arg planner_robot)"/>
    <arg name="planner_args" value="$(arg planner_args)"/>
    <arg name="end_with_executors" value="false"/>
    <arg name="record" value="false"/>
    <arg name="rviz" value="false"/>
  </include>
</launch>
