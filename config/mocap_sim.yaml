# mocap_sim: simulated OptiTrack + vrpn_client_ros (trajectory_tracking.nodes.mocap_sim).
# Publishes geometry_msgs/PoseStamped on <topic_prefix>/<body>/pose, frame frame_id, from a
# steady frame clock: frame k stamped T_0 + k / rate_hz, pose = ground truth at that time.

rate_hz: 10.0                  # publication rate [Hz] (the thesis' hardware: 10 Hz)
base_point_offset_m: 0.0476    # l [m]: the zb body is this far ahead of the centroid (2.2)
position_noise_m: 0.0005       # position noise [m]: std dev per axis (gaussian) or bound (bounded)
position_noise_model: gaussian # gaussian | bounded (uniform in +-position_noise_m per axis)
orientation_noise_rad: 0.0     # std dev of the yaw noise [rad]
seed: 1                        # noise seed; -1 = from the OS
topic_prefix: /vrpn_client_node
base_body: zb                  # rigid body at the base point (with the robot's orientation)
centroid_body: zc              # rigid body at the centroid
frame_id: world
odom_topic: odom               # ground truth from robot_sim
max_odom_age_s: 0.5            # do not publish from ground truth older than this [s]
catchup_s: 0.3                 # frames missed by a stall shorter than this are sent late, with
                               # their own stamps (a steady 10 Hz frame clock); longer: skipped [s]
# Service ~pause (std_srvs/SetBool): true stops the publication, false resumes it.
