# robot_sim's robot model (trajectory_tracking.nodes.robot_sim; trajectory_tracking.burger_model):
# the kinematic unicycle, or a TurtleBot3 Burger calibrated on a real run. Private parameters of
# robot_sim, loaded by launch/sim.launch after config/robot_sim.yaml (sim.launch model:=burger).
# The code declares the same names, defaults and ranges (trajectory_tracking.params; checked by
# test/unit/test_config_reference.py).
# Line format: name: default   # [unit] range; meaning   ([-]: dimensionless)

model: kinematic                       # kinematic | burger; kinematic: the clamped command acts at once; burger: through the calibrated actuation below

# The calibrated Burger (docs/README_burger_model.md): command dead time, firmware wheel
# targets (quantized, limited per wheel), wheel response (first-order lag, acceleration limit),
# wheel radii. Source: fitted by scripts/fit_burger on the thesis' hardware run CSV (the logo
# at 0.05 m/s, k = 2, m = 0.1, a 33.3 Hz loop): Nelder-Mead on the sample-by-sample distance
# between the replayed and the real base-point path; the data-sheet values are not fitted.
burger_dead_time_s: 0.06073            # [s] >= 0; fitted: a command acts this long after it arrives
burger_wheel_tau_s: 0.09909            # [s] >= 0; fitted: first-order time constant of each wheel's speed
burger_wheel_accel_max_radps2: 90.92   # [rad/s^2] > 0; fitted: wheel acceleration limit
burger_wheel_speed_step_radps: 0.02398 # [rad/s] >= 0; data sheet: wheel-speed target quantization (Dynamixel XL430 unit, 0.229 rev/min); 0: none
burger_wheel_speed_max_radps: 6.667    # [rad/s] > 0; data sheet: per-wheel speed limit (0.22 m/s over the wheel radius)
burger_wheel_radius_m: 0.033           # [m] > 0; data sheet: nominal wheel radius (the firmware's)
burger_wheel_separation_m: 0.16        # [m] > 0; data sheet: wheel separation
burger_speed_gain: 0.9827              # [-] > 0; fitted: true over nominal wheel radius (both wheels)
burger_turn_gain: 0.7535               # [-] > 0; fitted: nominal over effective wheel separation (the robot turns less than its wheel-speed difference says)
burger_wheel_ratio: 1.032              # [-] > 0; fitted: right over left wheel radius (turns the robot while it drives straight)
burger_heading_offset_rad: 0.06522     # [rad] in [-3.14159, 3.14159]; fitted: heading of the tracked body (the markers) minus the wheels' heading; odom and mocap report the body's
burger_noise_v_mps: 0.008              # [m/s] >= 0; fitted: actuation noise bound on v (replaces noise_v_mps under model burger)
burger_noise_w_radps: 0.08             # [rad/s] >= 0; fitted: actuation noise bound on w (replaces noise_w_radps under model burger)
