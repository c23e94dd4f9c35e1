"""The ROS layer (rospy): thin node wrappers over the pure core, each module with a ``main()``.

Nothing outside this sub-package imports ROS. Shared helpers (parameter reading with
validation, Pose <-> array conversion, finite checks) are in :mod:`.common`.
"""
