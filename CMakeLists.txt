# rosenv (repository root) is a developer helper, not a ROS executable.
#catkin_lint: ignore uninstalled_script
cmake_minimum_required(VERSION 3.0.2)
project(trajectory_tracking)

find_package(catkin REQUIRED)

catkin_python_setup()

catkin_package()

file(GLOB TT_SCRIPTS RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/scripts/*)
catkin_install_python(PROGRAMS ${TT_SCRIPTS}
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
