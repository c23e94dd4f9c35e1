# executor: every private parameter of the node (trajectory_tracking.nodes.executor) besides the
# robot model (config/burger.yaml, loaded first). This file is the reference: the code declares
# the same names, defaults and ranges (trajectory_tracking.params; test/unit/test_config_reference.py
# compares them), the docs point here.
#
# Line format: name: default   # [unit] range; meaning
#   [unit]: SI unit of a number, [-] dimensionless; none for strings and booleans.
#   range: > a, >= a, in (a, b], a | b | c (choices), non-empty (strings); none: any value.
#   A commented-out line is an optional parameter without default: unset has the meaning given.
# launch/robot.launch (in sim.launch, multi.launch) and hardware.launch load this file, then set
# trajectory, controller, heading_source, estimator, output_dir and the assumption delay_s from
# their args (robot.launch also link_delay_s, noise_v_max_mps and noise_w_max_radps; pose_timeout_s
# only when their pose_timeout arg is given).

# --- what and how
controller: robust           # open_loop | continuous | robust | intermittent | kanayama | pure_pursuit | mpc; the registry's controller; its Measures decide the rest: open_loop: the trajectory's velocities, no pose, odometry watched; robust: (3.2), continuous (2.7) and the baselines (tuned to the limits): a pose stream; intermittent: (4.6)/(4.22), poses on link/request at its triggers, heartbeat watched. (The former mode param is refused: closed_loop -> robust, intermittent -> intermittent, open_loop -> open_loop)
heading_source: orientation  # orientation | two_points | estimate; heading from the mocap quaternion, from zb and zc, or estimated (3.6)
start_on: receipt            # receipt | service; receipt: start when the trajectory and a first pose are there; service: on executor/start
trajectory: ""               # shipped trajectory name or CSV path; "": wait for one on trajectory_topic
segment_pause_s: 1.0         # [s] >= 0; stop between two segments of a multi-segment trajectory (executor/start resumes earlier)
exit_on_finish: true         # print the summary and shut down at the end (a required node then ends the launch); false: stay up in state finished
exit_on_error: true          # bad parameter/trajectory: publish zero, log fatal, exit 2; false: stay up in state error, publishing zero
output_dir: ""               # write run.csv, summary.json, run.png there at the end; "": none (the launches set it)

# --- gains of (2.8). Leave k and m unset to tune them by (2.18) from the trajectory's top speed
# (k = 1 /s, m = tune_margin * (min(v_max, l w_max) - v_r_max) / k); the choice is logged.
# k: 1.0                     # [1/s] > 0; gain k of (2.8); unset (or ""): tuned by (2.18)
# m: 0.05                    # [m] >= 0; saturation radius m of (2.8); unset (or ""): tuned by (2.18)
tune_margin: 0.9             # [-] in (0, 1]; fraction of the admissible m k of (2.18) used when tuning

# --- assumptions for the guarantees (3.8), (4.14) and the policy (4.18)/(4.22).
# Must bound the robot's real actuation noise (robot_sim: 0.01 m/s, 0.05 rad/s).
noise_v_max_mps: 0.01        # [m/s] >= 0; actuation-noise bound n̄_v (3.1)
noise_w_max_radps: 0.1       # [rad/s] >= 0; actuation-noise bound n̄_w (3.1); intermittent: noise_v_max_mps and this not both 0, and this > 0 unless p > 0
delay_s: 0.12                # [s] >= 0; worst age δ of a pose when used (link delay + one 10 Hz mocap period), for (3.3)/(3.8); must be < pose_timeout_s and >= link_delay_s (refused at start otherwise)
link_delay_s: 0.0            # [s] >= 0; the link's configured delay (sim.launch passes its delay arg); subtracted from the smallest pose age for the clock-offset estimate
clock_offset_tolerance_s: 0.05  # [s] > 0; warn when the pose stamps are this far behind/ahead of this clock (min of receive time - stamp over the last 100 poses, minus link_delay_s)

# --- intermittent policy (Chapter 4)
epsilon_m: 0.05              # [m] > 0; tolerance ε: after t_N the error stays under it (Lemma 9)
p: 0.25                      # [-] in [0, 1); margin p: p_k = min(p_min + p, 0.99) (Experiment 6: 0.25)
request_retry_s: 0.3         # [s] > 0; re-send an unanswered link/request after this long
request_lead_s: 0.0          # [s] >= 0; send the request this long before the trigger time
delay_bound_s: 0.0           # [s] >= 0; known bound Δ on a requested measurement's age when applied: the delayed policy (D.1)-(D.9) (THEORY 4.1); 0: Chapter 4's policy

# --- timing and safety
rate_hz: 120.0               # [Hz] > 0; cmd_vel rate (the thesis' hardware rate)
pose_timeout_s: 0.5          # [s] > 0; closed loop: no pose younger than this (by its stamp) -> zero velocity, state stale_pose; intermittent: a request unanswered this long
clock_back_tolerance_s: 0.1  # [s] >= 0; the clock stepping back by up to this holds the reference (zero velocity until it passes the old time again); more: reset, the run restarts
heartbeat_timeout_s: 0.5     # [s] > 0; intermittent: no link heartbeat (heartbeat_topic) this long -> dead link: zero velocity, state stale_pose, until heartbeats return and a fresh measurement arrives
odom_timeout_s: 0.5          # [s] > 0; no robot odometry (odom_topic) this long -> dead link: zero velocity, state stale_pose, the reference time held, until odometry returns (open loop; closed loop too with odom_watchdog)
odom_watchdog: true          # true: every closed-loop controller watches the robot's odometry too (a robot that no longer hears the executor while the mocap still sees it; unarmed until the first odometry); false: only open loop does
history_s: 3.0               # [s] > 0; command history kept for age compensation; must be > pose_timeout_s + one period
compensate_pose_age: true    # true: each pose is propagated from its stamp to now with the commands sent (2.1) before any controller gets it; false: used as measured, as if taken now (Chapter 4's reading of a late measurement: the error grows by about the speed times the pose's age); false is refused with an estimator or with delay_bound_s > 0 (its drift (D.1) assumes the propagation)

# --- plausibility gates and limits. A pose failing a gate is rejected, counted in the status
# (rejected_frame, rejected_arena, rejected_jump, rejected_zc_distance, rejected_heading) and logged
# once per episode (until a pose is accepted) with the numbers. The jump gate compares a pose with
# the last accepted one (the first pose passes it): it moved more than (sqrt(v_max² + l² w_max²) +
# jump_speed_margin_mps) dt + jump_noise_m, or turned more than (w_max + jump_turn_margin_radps) dt + jump_noise_rad.
allow_limits_above_robot: false  # true: accept v_max_mps / w_max_radps above the robot model's (config/burger.yaml), warned about every minute; false: refused at start
max_start_error_m: 1.0       # [m] > 0; a trajectory starting farther than this from the robot's base point is refused (a Path on arrival when a pose is there, else at the start; a parameter trajectory: state error)
arena_x_min_m: -5.0          # [m]; arena box: a base point outside it is rejected (reason arena)
arena_x_max_m: 5.0           # [m]; arena box, x upper bound (> arena_x_min_m)
arena_y_min_m: -5.0          # [m]; arena box, y lower bound
arena_y_max_m: 5.0           # [m]; arena box, y upper bound (> arena_y_min_m)
jump_speed_margin_mps: 0.25  # [m/s] >= 0; jump gate: added to the base-point speed limit sqrt(v_max² + l² w_max²) (0.258 m/s for the Burger)
jump_noise_m: 0.05           # [m] >= 0; jump gate: mocap noise and jitter allowance on the position
jump_turn_margin_radps: 2.0  # [rad/s] >= 0; jump gate: added to w_max for the heading
jump_noise_rad: 0.3          # [rad] >= 0; jump gate: noise allowance on the heading
zc_distance_tolerance_m: 0.02  # [m] > 0; when a zc sample of the same frame is there: |zb - zc| must be l_m within this (reason zc_distance)
zc_heading_tolerance_rad: 0.5  # [rad] > 0; heading_source orientation with a zc sample: the heading must be within this of atan2(zb - zc) (reason heading)
zc_pair_wait_s: 0.01         # [s] >= 0; heading_source orientation with a zc stream: a zb waits up to this for the zc of its frame (not usable meanwhile; its latency grows by the zb-to-zc gap), then is gated unpaired (refused if the last pair disagreed): no swapped body is ever used; 0: no wait

# --- heading_source: estimate (3.6)
estimate_gain: 0.5           # [-] in (0, 1]; weight of each new direction-of-travel reading
estimate_min_step_m: 0.004   # [m] > 0; smallest base-point displacement between two samples giving a reading

# --- pose estimator
estimator: ""                # "": the heading source alone; or a registered estimator NAME or NAME:PARAM=VALUE:... (orientation, two_points, estimate, ekf; e.g. ekf:use_yaw=1) fed the accepted poses and the commands, whose pose predicted to now the controller gets (ekf: positions only unless use_yaw=1, late poses fused at their stamps, Mahalanobis gate; docs/README_estimators.md)

# --- the probabilistic tube of a sweep (docs/README_montecarlo.md): shown in the status, not a guarantee
tube_table: ""               # "": none; or a sweep's sweep_tubes.json: at each start the tube U_p(t) of the running conditions (controller, l_m, the gains in force, noise_*_max bounds, delay_s = delay x dt; exact match, the largest of several; a point with relative noise never matches) is looked up, and the status carries its value at the reference time (tube_m, has_tube); none matching: one warning, no tube
tube_probability: 0.99       # [-] in (0, 1); p of the tube shown (a sweep's table has 0.99 and 0.999)

# --- topics and frames
trajectory_topic: trajectory # non-empty; nav_msgs/Path (poses' header.stamp = sample times), used when trajectory is "" or not running
zb_topic: link/zb/pose       # non-empty; delivered base-point poses (geometry_msgs/PoseStamped)
zc_topic: link/zc/pose       # non-empty; delivered centroid poses (heading_source two_points)
cmd_vel_topic: cmd_vel       # non-empty; the commands (geometry_msgs/Twist)
request_topic: link/request  # non-empty; a controller with triggers (intermittent): measurement requests (std_msgs/Header)
heartbeat_topic: link/heartbeat  # intermittent: the link's heartbeat (std_msgs/UInt32, heartbeat_timeout_s); "": not watched (a dead link is then seen only at the next trigger + pose_timeout_s)
odom_topic: odom             # the robot's odometry (nav_msgs/Odometry, odom_timeout_s; open loop, closed loop with odom_watchdog); "": not watched (a dead robot link is then not seen in open loop, and in closed loop only when the poses stop)
frame_id: world              # frame of the reference and the markers, and the frame_id every delivered pose must have (pose gate); "": any frame accepted

# --- loop
loop: monotonic              # monotonic | rate | timer; monotonic: thread on absolute monotonic deadlines (best jitter; rate under /use_sim_time); rate: thread + rospy.Rate; timer: rospy.Timer
phase_lock: true             # monotonic loop: nudge the phase (<= phase_lock_max_us per period) so ticks fall phase_lock_target_us after pose arrivals
phase_lock_max_us: 150.0     # [us] >= 0; largest phase shift per period
phase_lock_target_us: 1000.0 # [us] >= 0; where a tick should fall after a pose arrival (covers the arrivals' jitter)
phase_lock_gain: 0.3         # [-] in (0, 1]; share of each arrival's phase error corrected (follows the mean phase, not each arrival)
pull_in_us: 2500.0           # [us] >= 0; monotonic loop: a fresh pose with the next tick more than this away runs that tick now in place of the next one, only while the loop is on its grid (one short period; the next ticks come 1/rate_hz + catchup_margin_us apart until back on the grid, so the rate is unchanged): bounds the pose-to-command latency when a pose misses its phase-locked tick; 0: off
catchup_s: 1.0               # [s] >= 0; monotonic loop: a stall's missed ticks are caught up (periods >= 1/rate_hz - catchup_margin_us, within the rate cap floor(1.01 rate_hz) per second, so a long stall takes about its missed ticks in seconds) up to this far behind the grid; further, they are dropped and the grid restarts one period after now (smaller: fewer cap waits on a freezing host, fewer ticks)
catchup_margin_us: 1500.0    # [us] > 0; monotonic loop: behind the grid after a stall no period is shorter than 1/rate_hz minus this (and, ahead of it after a pull-in, none longer than plus this): the loop returns to its grid without a burst; must be <= 1e6/rate_hz

# --- outputs
status_rate_hz: 10.0         # [Hz] > 0; executor/status (trajectory_tracking/TrackingStatus) and executor/status_json (std_msgs/String, JSON)
reference_rate_hz: 30.0      # [Hz] > 0; executor/reference (geometry_msgs/PointStamped)
marker_rate_hz: 2.0          # [Hz] > 0; executor/markers (visualization_msgs/MarkerArray)

# --- diagnostics: /diagnostics (diagnostic_msgs/DiagnosticArray, diagnostic_updater), one status per
# check named "executor: <check>"; levels and meanings in docs/README_executor.md (Diagnostics)
diagnostics_rate_hz: 1.0     # [Hz] >= 0; publication rate of /diagnostics; 0: none
diag_pose_age_warn_s: 0.25   # [s] > 0; "pose age", closed loop: the latest accepted pose older than this (now - stamp) is a WARN
diag_pose_age_error_s: 0.5   # [s] > 0; "pose age": older than this an ERROR while tracking (>= diag_pose_age_warn_s; the watchdog's pose_timeout_s by default)
diag_pose_rate_warn_hz: 8.0  # [Hz] >= 0; "pose rate", closed loop: fewer accepted poses per second (over diag_rate_window_s) is a WARN (the mocap streams 10 Hz)
diag_pose_rate_error_hz: 4.0 # [Hz] >= 0; "pose rate": fewer than this an ERROR while tracking (<= diag_pose_rate_warn_hz)
diag_cmd_rate_warn_ratio: 0.95   # [-] in (0, 1]; "command rate": cmd_vel per second below this fraction of rate_hz (or above 2 minus it) is a WARN
diag_cmd_rate_error_ratio: 0.8   # [-] in (0, 1]; "command rate": below this fraction of rate_hz an ERROR (<= diag_cmd_rate_warn_ratio)
diag_rate_window_s: 2.0      # [s] > 0; the pose and command rates are counted over the last this many seconds
publish_ticks: true          # publish executor/tick (std_msgs/Header, queue 100) right after every cmd_vel; measured ~30 µs per tick, ~140 µs p50 with a recorder subscribed
