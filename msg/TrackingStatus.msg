# The executor's typed status (topic executor/status, 10 Hz, latched).
#
# This file is the one home of the fields' meaning; docs/README_executor.md lists the fields
# and points here. Units are SI unless the name says otherwise (_ms: milliseconds, _hz: hertz).
# A float64 that is not available (before the start, no bound for the parameters, not this
# mode, not measured yet) is NaN; a count is a uint32 (it wraps after 2^32 - 1). The full
# dictionary, with the rejection counters, the watchdogs and the constant parameters, is the
# JSON of executor/status_json (std_msgs/String).

# stamp: ROS time at which the status was taken; frame_id: the executor's world frame
std_msgs/Header header

# -- state
# waiting | ready | running | paused | stale_pose | finished | error (see the executor docs)
string state
# why the state is what it is (e.g. stale_pose, end of segment 0, the error message in error)
string reason
# controller mode: open_loop | closed_loop | intermittent
string mode
# heading source: orientation | two_points | estimate
string heading_source

# -- tracking
# trajectory time tau [s] (frozen during stops and stale poses); NaN before the start
float64 t
# ROS time of the start [s]; NaN before the start
float64 t_start
# index of the trajectory segment being run (0 before the start)
uint32 segment
# ||z_r - z_b_hat|| [m], with the predicted (closed loop) or model (open loop, intermittent)
# base point; NaN unless running or paused
float64 e_norm
# the error bound in force [m]: (3.8) in closed loop, e_upper (4.14) in intermittent mode;
# NaN when none holds (no bound for the parameters, not running)
float64 bound
# intermittent mode: e_upper (4.14) of the current plan [m]; NaN in the other modes
float64 e_upper
# gains in force: k [1/s] and the saturation radius m [m] of (2.8); NaN before they are tuned
float64 k
float64 m

# -- the last command (cmd_vel, after the clamp)
# linear velocity [m/s]; NaN before the first command
float64 v
# angular velocity [rad/s]; NaN before the first command
float64 w
# the law asked for more than the limits for the last command (the clamp acted)
bool saturated
# commands sent, of which saturated while tracking, of which beyond the limits (should stay 0)
uint32 commands
uint32 saturated_commands
uint32 velocity_limit_violations

# -- measurements and communication
# poses used (closed loop) or triggers (intermittent)
uint32 transmissions
# intermittent mode: measurements incorporated, measurement requests sent
uint32 triggers
uint32 requests
# intermittent mode: ROS time of the next trigger [s]; NaN otherwise
float64 next_trigger
# poses received, accepted, and rejected (any reason; the reasons: executor/status_json)
uint32 poses_received
uint32 poses_accepted
uint32 rejected_poses
# age of the latest pose on arrival [s] (receive time - stamp); NaN before the first
float64 pose_age
# offset of the pose stamps behind (> 0) this clock [s]; NaN before 20 poses
float64 clock_offset
# watchdog trips (no fresh pose), resets after ROS time moved backwards, exceptions caught in
# the control law (zero was sent; should stay 0)
uint32 stale_events
uint32 time_resets
uint32 internal_errors

# -- the command loop
# configured and measured cmd_vel rate [Hz] (measured: NaN before two ticks)
float64 rate_hz
float64 rate_achieved_hz
# |period - 1/rate_hz| of the last 8192 ticks: median, 99th percentile, largest [ms]
float64 period_jitter_p50_ms
float64 period_jitter_p99_ms
float64 period_jitter_max_ms
# from a pose's arrival to the first command computed from it: median, 99th percentile [ms]
float64 latency_p50_ms
float64 latency_p99_ms
# monotonic loop: how far behind its grid [ms] (NaN for the rate loop), stalls after which
# ticks were dropped, ticks dropped, ticks run early for a fresh pose
float64 loop_behind_ms
uint32 loop_resyncs
uint32 loop_dropped_ticks
uint32 pull_ins
