# rosenv (repository root) is a developer helper, not a ROS executable.
#catkin_lint: ignore uninstalled_script
cmake_minimum_required(VERSION 3.0.2)
project(trajectory_tracking)

find_package(catkin REQUIRED COMPONENTS dynamic_reconfigure message_generation std_msgs)

catkin_python_setup()

# msg/TrackingStatus.msg: the executor's typed status (generated into the package's Python
# namespace, trajectory_tracking.msg; src/trajectory_tracking/__init__.py extends its path)
add_message_files(FILES TrackingStatus.msg)
generate_messages(DEPENDENCIES std_msgs)

# cfg/Executor.cfg: the executor's live tuning (dynamic_reconfigure; generated into
# trajectory_tracking.cfg.ExecutorConfig, its declarations read from src/trajectory_tracking/params.py)
generate_dynamic_reconfigure_options(cfg/Executor.cfg)

catkin_package(CATKIN_DEPENDS dynamic_reconfigure message_runtime std_msgs)

# install(PROGRAMS) rather than catkin_install_python(): the scripts' shebang is already
# `/usr/bin/env python3`, and no devel-space relay (which would pin /usr/bin/python3 and
# hide the venv's packages from ./rosenv) is generated.
install(PROGRAMS
  scripts/check_hardware
  scripts/check_launch_args
  scripts/compare
  scripts/executor
  scripts/experiments
  scripts/fit_burger
  scripts/generate_trajectories
  scripts/hardware_to_bag
  scripts/import_thesis_trajectory
  scripts/link
  scripts/mocap_sim
  scripts/planner
  scripts/report
  scripts/rerecord_bags
  scripts/robot_sim
  scripts/simulate
  scripts/sweep
  scripts/wait_nodes
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY config launch rviz trajectories
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB TT_ROSTESTS RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/rostest/*.test)
  foreach(T ${TT_ROSTESTS})
    add_rostest(${T})
  endforeach()
endif()
