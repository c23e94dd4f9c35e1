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
  <!-- msg/TrackingStatus.msg (the executor's typed status) -->
  <build_depend>message_generation</build_depend>
  <build_depend>std_msgs</build_depend>
  <!-- cfg/Executor.cfg (live tuning): generated at build time, the server and client at run time -->
  <build_depend>dynamic_reconfigure</build_depend>
  <build_export_depend>dynamic_reconfigure</build_export_depend>
  <exec_depend>dynamic_reconfigure</exec_depend>
  <build_export_depend>std_msgs</build_export_depend>
  <exec_depend>message_runtime</exec_depend>

  <!-- Run-time dependencies: rosdep install (from-paths src, ignore-src; docs/INSTALL.md) installs
       them on Ubuntu 20.04 + Noetic. Keys checked against rosdistro's rosdep/base.yaml and python.yaml. -->
  <exec_depend>rospy</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>diagnostic_updater</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <!-- rerecord_bags calls the rostopic and rosparam tools; the docs' operating commands use
       rosservice (pause the mocap) and rosnode (kill a node) -->
  <exec_depend>rostopic</exec_depend>
  <exec_depend>rosparam</exec_depend>
  <exec_depend>rosservice</exec_depend>
  <exec_depend>rosnode</exec_depend>
  <!-- Python packages (rosdep keys of python.yaml). rosbags is on PyPI only: key
       python3-rosbags-pip (pip install rosbags; pip picks 0.9.x on Python 3.8, whose last
       release for 3.8/3.9 is 0.9.x, and >= 0.10 on Python >= 3.10). -->
  <!-- numpy at build time too: the dynamic_reconfigure generator runs cfg/Executor.cfg, which imports the core -->
  <build_depend condition="$ROS_PYTHON_VERSION == 3">python3-numpy</build_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-numpy</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-matplotlib</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-pygame</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-yaml</exec_depend>
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-rosbags-pip</exec_depend>
  <!-- The MPC baseline (controllers/mpc.py) solves its QP with OSQP, which needs scipy's sparse
       matrices: python3-scipy is a python.yaml key (Ubuntu's package). OSQP has no rosdep key:
       rosdistro's rosdep/python.yaml (and base.yaml) hold no osqp entry, neither an apt one nor
       a pip one (no python3-osqp-pip; checked on the 2026-08-22 snapshot), and an unknown key would
       make `rosdep install` fail for the whole package. It comes from PyPI (requirements.txt:
       `python3 -m pip install osqp`, docs/INSTALL.md); without it the mpc controller alone cannot
       start (its ImportError), the other controllers run. -->
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-scipy</exec_depend>
  <!-- The Monte Carlo sweep (montecarlo.py, sweep.py): tqdm draws its progress bar (python3-tqdm,
       a python.yaml key). dask and pyarrow have no rosdep key (python.yaml has neither, checked
       on the same snapshot): they come from PyPI (requirements.txt, Python >= 3.9 only); without
       them the sweep runs in one process and writes CSV instead of Parquet. -->
  <exec_depend condition="$ROS_PYTHON_VERSION == 3">python3-tqdm</exec_depend>
  <!-- Only launch/hardware.launch needs these: vrpn_client_ros (released for Noetic; not packaged
       for Debian 12, where the sim route runs without it: sim.launch never names it, and
       `roslaunch-check launch/hardware.launch` fails there until it is built from source) and
       rviz (rviz:=true on any launch file; optional on Debian 12: apt-get install rviz). On
       Debian 12 `rosdep install` is not used (docs/INSTALL.md); a rosdep run there skips them with
       its skip-keys option: "vrpn_client_ros rviz". -->
  <exec_depend>vrpn_client_ros</exec_depend>
  <exec_depend>rviz</exec_depend>

  <test_depend>rostest</test_depend>
  <test_depend condition="$ROS_PYTHON_VERSION == 3">python3-pytest</test_depend>
  <!-- test/xvfb: the planner's real window under a virtual X server, driven by xdotool -->
  <test_depend>xvfb</test_depend>
  <test_depend>xdotool</test_depend>

  <export>
  </export>
</package>
