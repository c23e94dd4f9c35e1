# mocap_sim: simulated OptiTrack + vrpn_client_ros (trajectory_tracking.nodes.mocap_sim). Every
# private parameter of the node; loaded by launch/sim.launch and launch/multi.launch, whose args
# override some. The
# code declares the same names, defaults and ranges (trajectory_tracking.params; checked by
# test/unit/test_config_reference.py).
# Publishes geometry_msgs/PoseStamped on <topic_prefix>/<body>/pose, frame frame_id, from a
# steady frame clock: frame k stamped T_0 + k / rate_hz, pose = ground truth at that time.
# Service ~pause (std_srvs/SetBool): true stops the publication, false resumes it.
# TF (broadcast_tf_*): frame_id -> base_body and frame_id -> centroid_body, like vrpn_client_ros.
# Line format: name: default   # [unit] range; meaning   ([-]: dimensionless)

rate_hz: 10.0                  # [Hz] > 0; publication rate (the thesis' hardware: 10 Hz)
base_point_offset_m: 0.0476    # [m] > 0; ℓ (= burger.yaml's l_m): the zb body is this far ahead of the centroid (2.2)
position_noise_m: 0.0005       # [m] >= 0; position noise: std dev per axis (gaussian) or bound (bounded)
position_noise_model: gaussian # gaussian | bounded; bounded: uniform in +-position_noise_m per axis
orientation_noise_rad: 0.0     # [rad] >= 0; std dev of the (gaussian) yaw noise
seed: 1                        # [-] >= -1; noise seed; -1: from the OS
topic_prefix: /vrpn_client_node  # prefix of the pose topics
base_body: zb                  # non-empty; rigid body at the base point (with the robot's orientation)
centroid_body: zc              # non-empty; rigid body at the centroid
frame_id: world                # non-empty; frame of the poses
broadcast_tf_base_body: true   # with each frame, the TF frame_id -> base_body (on /tf, stamped like the pose, same values), as vrpn_client_ros' broadcast_tf: true does
broadcast_tf_centroid_body: true  # likewise the TF frame_id -> centroid_body
odom_topic: odom               # non-empty; ground truth from robot_sim (nav_msgs/Odometry)
max_odom_age_s: 0.5            # [s] > 0; do not publish from ground truth older than this
catchup_s: 0.3                 # [s] >= 0; frames missed by a stall shorter than this are sent late, with their own stamps (a steady frame clock); longer: skipped
robot_namespaces: ""           # several robots (launch/multi.launch), space separated, e.g. "tb3_0 tb3_1": the odometry of each from odom_topic in its namespace (/tb3_0/odom), its bodies <ns>/base_body and <ns>/centroid_body (<topic_prefix>/tb3_0/zb/pose, TF child tb3_0/zb), one frame clock for all; "": one robot, the names above
