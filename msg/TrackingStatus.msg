# The executor's typed status (topic executor/status, 10 Hz, latched).
# The meaning of each field is documented in one place: docs/README_executor.md, "Status".
# Units: SI unless the name says otherwise (_ms milliseconds, _hz hertz). A float64 that is
# not available is NaN (but the estimator's, see below); a count is a uint32. The whole status dictionary, with what is left
# out here, is the JSON of executor/status_json (std_msgs/String).

std_msgs/Header header          # stamp: ROS time of the status; frame_id: the world frame

# -- state
string state                    # waiting ready running paused stale_pose suspended stopped finished error
string reason
string controller               # a name of the controller registry (trajectory_tracking.controllers.registry)
string heading_source           # orientation two_points estimate

# -- tracking
float64 t                       # [s] trajectory time
float64 t_start                 # [s] ROS time of the start
uint32 segment
float64 e_norm                  # [m]
float64 bound                   # [m] (3.8) for a pose stream, e_upper (4.14) with triggers
float64 e_upper                 # [m] with triggers only
float64 k                       # [1/s]
float64 m                       # [m]

# -- the last command
float64 v                       # [m/s]
float64 w                       # [rad/s]
bool saturated
uint32 commands
uint32 saturated_commands
uint32 velocity_limit_violations

# -- measurements and communication
uint32 transmissions
uint32 triggers
uint32 requests
float64 next_trigger            # [s] ROS time
uint32 poses_received
uint32 poses_accepted
uint32 rejected_poses
float64 pose_age                # [s]
float64 clock_offset            # [s]
uint32 stale_events
uint32 time_resets
uint32 internal_errors

# -- the command loop
float64 rate_hz                 # [Hz]
float64 rate_achieved_hz        # [Hz]
float64 period_jitter_p50_ms    # [ms]
float64 period_jitter_p99_ms    # [ms]
float64 period_jitter_max_ms    # [ms]
float64 latency_p50_ms          # [ms]
float64 latency_p99_ms          # [ms]
float64 loop_behind_ms          # [ms]
uint32 loop_resyncs
uint32 loop_dropped_ticks
uint32 pull_ins

# -- the estimator (parameter estimator; "", false and 0 without one). Never NaN: the sigmas and
# cov_xy are 0 unless has_covariance (the estimator has a covariance at the last pose used).
string estimator                # the parameter: "" (the heading source alone) or NAME[:PARAM=VALUE:...]
bool estimator_running
bool has_covariance
float64 sigma_x_m               # [m] 1-sigma of the centroid's x
float64 sigma_y_m               # [m]
float64 sigma_theta_rad         # [rad]
float64 cov_xy_m2               # [m^2] the x-y covariance (the position ellipse's tilt)
uint32 estimator_fused
uint32 estimator_rejected_gate
uint32 estimator_too_old
uint32 estimator_dropped
uint32 estimator_not_news

# -- the probabilistic tube of a sweep (parameter tube_table): U_p(t) at the reference time, for
# the running conditions. Never NaN: tube_m and tube_probability are 0 unless has_tube.
bool has_tube
float64 tube_m                  # [m]
float64 tube_probability        # [-] p of U_p (parameter tube_probability)
