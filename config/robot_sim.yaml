# robot_sim: simulated TurtleBot3 Burger (trajectory_tracking.nodes.robot_sim).
# Private parameters of the node; loaded by launch/sim.launch, whose args override some of them.

# Integration timer [Hz]. Faster than the 120 Hz commands; each command also integrates the
# previous one exactly up to its arrival, so this rate only sets how often the noise changes
# and how fresh the state is between commands.
integration_rate_hz: 400.0
# Odometry (nav_msgs/Odometry on `odom`) and TF publication rate [Hz] (<= integration rate).
odom_rate_hz: 100.0

# OpenCR firmware behaviour of a Burger: clamp each velocity, stop after silence.
v_max_mps: 0.22        # |v| clamp [m/s]
w_max_radps: 2.84      # |w| clamp [rad/s]
cmd_timeout_s: 0.5     # cmd_vel silent this long -> zero velocity [s]

# Bounded actuation noise (3.1): the robot executes v + n_v, w + n_w while it is commanded
# to move, |n_v| <= noise_v_mps, |n_w| <= noise_w_radps.
noise_v_mps: 0.01      # [m/s]   (realistic Burger: wheel slip, motor tracking)
noise_w_radps: 0.05    # [rad/s]
noise_model: smooth    # smooth (sum of random-phase sinusoids, bounded) | uniform (i.i.d. per step)
noise_f_max_hz: 1.0    # highest frequency of the smooth noise [Hz]
seed: 0                # noise seed; -1 = from the OS

# Initial centroid pose (used when initial_pose_from_trajectory is empty).
initial_x_m: 0.0
initial_y_m: 0.0
initial_theta_rad: 0.0
# Shipped trajectory name or CSV path: start the base point at its first point plus the
# offsets, heading along its initial direction plus initial_offset_theta_rad.
initial_pose_from_trajectory: ""
initial_offset_x_m: 0.0
initial_offset_y_m: 0.0
initial_offset_theta_rad: 0.0
base_point_offset_m: 0.0476   # l [m], to place the centroid behind the base point

odom_frame: odom
base_frame: base_footprint
publish_tf: true
world_frame: world         # static identity TF world -> odom (sim: odom is the mocap frame; '' disables)
