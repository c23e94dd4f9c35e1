# robot_sim: simulated TurtleBot3 Burger (trajectory_tracking.nodes.robot_sim). Every private
# parameter of the node; loaded by launch/robot.launch (in sim.launch, multi.launch), whose args
# override some of them. The code
# declares the same names, defaults and ranges (trajectory_tracking.params; checked by
# test/unit/test_config_reference.py).
# Line format: name: default   # [unit] range; meaning   ([-]: dimensionless)

# Integration timer. Faster than the 120 Hz commands; each command also integrates the
# previous one exactly up to its arrival, so this rate only sets how often the noise changes
# and how fresh the state is between commands.
integration_rate_hz: 400.0     # [Hz] > 0; integration timer rate
odom_rate_hz: 100.0            # [Hz] > 0; odometry (nav_msgs/Odometry on odom) and TF rate (<= integration rate)

# OpenCR firmware behaviour of a Burger: clamp each velocity, stop after silence
# (limits equal to config/burger.yaml, the executor's robot model).
v_max_mps: 0.22                # [m/s] > 0; |v| clamp
w_max_radps: 2.84              # [rad/s] > 0; |w| clamp
cmd_timeout_s: 0.5             # [s] > 0; cmd_vel silent this long -> zero velocity (OpenCR CONTROL_MOTOR_TIMEOUT)

# Bounded actuation noise (3.1): the robot executes v + n_v, w + n_w while it is commanded
# to move, |n_v| <= noise_v_mps, |n_w| <= noise_w_radps.
noise_v_mps: 0.01              # [m/s] >= 0; bound n̄_v (realistic Burger: wheel slip, motor tracking)
noise_w_radps: 0.05            # [rad/s] >= 0; bound n̄_w
noise_model: smooth            # smooth | uniform; smooth: sum of random-phase sinusoids (bounded); uniform: i.i.d. per integration step
noise_f_max_hz: 1.0            # [Hz] > 0; highest frequency of the smooth noise (lowest: min(0.05 Hz, this))
seed: 0                        # [-] >= -1; noise seed; -1: from the OS

# Initial centroid pose (used when initial_pose_from_trajectory is "").
initial_x_m: 0.0               # [m]; initial centroid x
initial_y_m: 0.0               # [m]; initial centroid y
initial_theta_rad: 0.0         # [rad]; initial heading
# Start from a trajectory instead: base point at its first point plus the offsets, heading
# along its initial direction plus initial_offset_theta_rad (overrides initial_*).
initial_pose_from_trajectory: ""  # shipped trajectory name or CSV path; "": use initial_*
initial_offset_x_m: 0.0        # [m]; base-point start offset along x
initial_offset_y_m: 0.0        # [m]; base-point start offset along y
initial_offset_theta_rad: 0.0  # [rad]; heading offset from the trajectory's initial direction
base_point_offset_m: 0.0476    # [m] > 0; ℓ (= burger.yaml's l_m), to place the centroid behind the base point

odom_frame: odom               # non-empty; frame of the odometry and parent of the TF
base_frame: base_footprint     # non-empty; child frame of the odometry and the TF
publish_tf: true               # broadcast the TF odom_frame -> base_frame
world_frame: world             # with publish_tf: static identity TF world_frame -> odom_frame (in simulation odom is the mocap frame, so RViz's fixed frame world holds the tree); "": none
