<?xml version="1.0"?>
<package format="3">
  <name>trajectory_tracking</name>
  <version>0.1.0</version>
  <description>
    Time-parametrized trajectory tracking for differential-drive robots (TurtleBot3 Burger
    first) under actuation noise and imperfect communication: saturated feedback
    linearization on a base point, its robust form under delayed position-only
    measurement, and an event-triggered (intermittent) form, with their guarantees,
    a simulated TurtleBot3 and OptiTrack, a hand-drawn trajectory planner and bag tools.
  </description>
  <maintainer email="maintainers@trajectory-tracking.invalid">trajectory_tracking maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <exec_depend>rospy</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-numpy</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-matplotlib</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-pygame</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend>rostopic</test_depend>
  <test_depend condition="$ROS_PYTHON_VERSION == 3">python3-pytest</test_depend>

  <export>
  </export>
</package>
