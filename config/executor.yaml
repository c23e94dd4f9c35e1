# executor: control, communication and safety parameters (trajectory_tracking.nodes.executor).
# Private parameters of the node; sim.launch / the tests set trajectory, mode, heading_source,
# pose_timeout_s and output_dir on top of these. Units in the names; docs/README_executor.md
# lists every parameter with its default.

# --- what and how
# mode: closed_loop          # open_loop | closed_loop (3.2) | intermittent (4.6)/(4.22); set by the launch
# heading_source: orientation  # orientation (mocap quaternion) | two_points (zb, zc) | estimate (3.6)
start_on: receipt          # receipt: start when the trajectory and a first pose are there | service: executor/start
segment_pause_s: 1.0       # stop between two segments of a multi-segment trajectory [s], >= 0
exit_on_finish: true       # print the summary and shut down at the end (the required node ends the launch)

# --- gains of (2.8). Leave k and m unset to tune them by (2.18) from the trajectory's top speed
# (k = 1 /s, m = tune_margin * (min(v_max, l w_max) - v_r_max) / k); the choice is logged.
# k: 1.0                   # [1/s], > 0
# m: 0.05                  # [m], >= 0
tune_margin: 0.9           # fraction of the admissible m k of (2.18) used when tuning, in (0, 1]

# --- assumptions for the guarantees (3.8), (4.14) and the policy (4.18)/(4.22).
# Must bound the robot's real actuation noise (robot_sim: 0.01 m/s, 0.05 rad/s).
noise_v_max_mps: 0.01      # n̄_v [m/s], >= 0
noise_w_max_radps: 0.1     # n̄_w [rad/s], >= 0 (> 0 in intermittent mode)
delay_s: 0.12              # worst age δ of a pose when used (link delay + one 10 Hz mocap period) [s]

# --- intermittent policy (Chapter 4)
epsilon_m: 0.05            # tolerance ε [m], > 0: after t_N the error stays under it (Lemma 9)
p: 0.25                    # margin p in [0, 1): p_k = min(p_min + p, 0.99) (Experiment 6: 0.25)
request_retry_s: 0.3       # re-send an unanswered link/request after this long [s]
request_lead_s: 0.0        # send the request this long before the trigger time [s]

# --- timing and safety
rate_hz: 120.0             # cmd_vel rate [Hz], > 0 (the thesis' hardware rate)
# pose_timeout_s: 0.5      # closed loop: no pose younger than this -> zero velocity, state stale_pose [s]
history_s: 3.0             # command history kept for age compensation [s]

# --- heading_source: estimate (3.6)
estimate_gain: 0.5         # weight of each new direction-of-travel reading, in (0, 1]
estimate_min_step_m: 0.004 # smallest base-point displacement between two samples giving a reading [m]

# --- node
loop: monotonic            # monotonic (absolute deadlines, best jitter) | rate (rospy.Rate thread) | timer (rospy.Timer)
phase_lock: true           # nudge the loop phase (<= phase_lock_max_us per period) so ticks follow pose arrivals
phase_lock_max_us: 150.0   # largest phase shift per period [us]
phase_lock_target_us: 1000.0  # where a tick should fall after a pose arrival [us] (covers the arrivals' jitter)
phase_lock_gain: 0.3       # share of each arrival's phase error corrected, in (0, 1] (follows the mean phase, not each arrival)
pull_in_us: 2500.0        # monotonic loop: a fresh pose with the next tick more than this away [us] runs that tick now (0: off)
catchup_s: 1.0            # monotonic loop: ticks missed in a stall are still sent while the loop is less than this behind [s]; further behind it resynchronises
catchup_margin_us: 1500.0  # monotonic loop: while catching up no period is shorter than 1/rate_hz minus this [us] (no bursts); 1e6/rate_hz = all at once
status_rate_hz: 10.0       # executor/status (JSON) [Hz]
reference_rate_hz: 30.0    # executor/reference (PointStamped) [Hz]
marker_rate_hz: 2.0        # executor/markers [Hz]
# exit_on_error: true      # bad parameter/trajectory: publish zero, log fatal, exit 2 (false: stay up in state error)
# output_dir: ""           # write run.csv, summary.json, run.png there at the end (set by the launch)
