# planner: the hand-drawn trajectory planner window (trajectory_tracking.nodes.planner).
# Private parameters of the node; loaded by launch/hand_drawn.launch, whose args override some.

# Arena, drawn to scale (world frame of the motion capture). Lower-left corner: by default the
# arena is centred on the world origin (arena_x_min_m = -arena_width_m / 2, same for y);
# hand_drawn.launch sets them from its args.
arena_width_m: 1.5        # [m]
arena_height_m: 1.5       # [m]
# arena_x_min_m: -0.75    # [m]
# arena_y_min_m: -0.75    # [m]
window_width_px: 1100     # window size [px]; the arena takes the left part, the text panel 360 px
window_height_px: 760
fps: 30.0                 # window frame rate [Hz] (the executor's 120 Hz loop is another node)

# Speed selector (Up/Down). The speed is capped where the (2.15) bounds, with the executor's
# k, m and the robot's actual starting error, would exceed v_max or w_max.
speed_mps: 0.05           # initial speed [m/s]
speed_step_mps: 0.005     # per arrow press [m/s]
speed_min_mps: 0.005      # smallest speed [m/s]
ds_m: 0.005               # arc-length spacing of the trajectory samples [m]

# Gains: taken from the executor's parameters (executor_ns/k, m, tune_margin, l_m, v_max_mps,
# w_max_radps); k, m unset there = tuned per trajectory by (2.18), mirrored by the preview.
# Setting k or m here changes only the preview: set them on the executor too (hand_drawn.launch
# args k, m do both).
executor_ns: /executor
# k: 1.0
# m: 0.05

pose_topic: /vrpn_client_node/zb/pose   # mocap base point (sim or vrpn_client_ros)
load_file: ""             # trajectory file or shipped name for the l key (multi-segment: one space per segment)
# save_dir: ~/.ros/trajectory_tracking/drawn           # where s saves (default)
# screenshot_path: ~/.ros/trajectory_tracking/planner.png   # where p / SIGUSR1 writes (default)
send_wait_s: 3.0          # how long to wait for the executor to subscribe to `trajectory` [s]
stop_repeats: 5           # zero cmd_vel messages published when quitting
cmd_vel_topic: cmd_vel    # where they go (hand_drawn.launch sets the robot's topic with hardware:=true)
load_at_start: false     # load load_file when the window opens (hand_drawn.launch: true when its load arg is set)
