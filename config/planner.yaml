# planner: the hand-drawn trajectory planner window (trajectory_tracking.nodes.planner). Every
# private parameter of the node; loaded by launch/hand_drawn.launch, launch/multi.launch and
# launch/lab/pc.launch, whose args override some.
# The code declares the same names, defaults and ranges (trajectory_tracking.params; checked by
# test/unit/test_config_reference.py).
# Line format: name: default   # [unit] range; meaning   ([-]: dimensionless)
#   A commented-out line is an optional parameter without default: unset has the meaning given.

# Arena, drawn to scale (world frame of the motion capture). By default centred on the world
# origin; hand_drawn.launch sets the corner from its args.
arena_width_m: 1.5        # [m] > 0; arena width
arena_height_m: 1.5       # [m] > 0; arena height
# arena_x_min_m: -0.75    # [m]; world x of the arena's left edge; unset: -arena_width_m / 2
# arena_y_min_m: -0.75    # [m]; world y of the arena's bottom edge; unset: -arena_height_m / 2
window_width_px: 1100     # [px] > 0; window width; the arena takes the left part, the text panel 360 px
window_height_px: 760     # [px] > 0; window height
fps: 30.0                 # [Hz] > 0; window frame rate (the executor's 120 Hz loop is another node)

# Speed selector (Up/Down). The speed is capped where the (2.15) bounds, with the executor's
# k, m and the robot's actual starting error, would exceed v_max or w_max.
speed_mps: 0.05           # [m/s] > 0; initial speed
speed_step_mps: 0.005     # [m/s] > 0; per arrow press
speed_min_mps: 0.005      # [m/s] > 0; smallest speed
ds_m: 0.005               # [m] > 0; arc-length spacing of the trajectory samples

# Gains and limits: taken from the executor's parameters (executor_ns/k, m, tune_margin, l_m,
# v_max_mps, w_max_radps; their defaults when unset there); k, m unset there = tuned per
# trajectory by (2.18), mirrored by the preview. Setting k or m here changes only the preview:
# set them on the executor too (hand_drawn.launch's args k, m do both).
executor_ns: /executor    # namespace of the executor's private parameters
# controller: robust      # open_loop | continuous | robust | intermittent | kanayama | pure_pursuit | mpc; the executor's controller, for the display (triggers shown when its Measures trigger); unset: executor_ns/controller, else robust
# k: 1.0                  # [1/s] > 0; preview gain k of (2.8); unset (or ""): executor_ns/k
# m: 0.05                 # [m] >= 0; preview saturation m of (2.8); unset (or ""): executor_ns/m

pose_topic: /vrpn_client_node/zb/pose   # non-empty; mocap base point (sim or vrpn_client_ros)
load_file: ""             # trajectory file or shipped name for the l key (multi-segment: one space per segment)
load_at_start: false      # load load_file when the window opens (hand_drawn.launch: true when its load arg is set)
# save_dir: ~/.ros/trajectory_tracking/drawn   # where s saves; unset: $ROS_HOME/trajectory_tracking/drawn
# screenshot_path: ~/.ros/trajectory_tracking/planner.png   # where p / SIGUSR1 writes; unset: $ROS_HOME/trajectory_tracking/planner.png
send_wait_s: 3.0          # [s] > 0; how long to wait for the executor to subscribe to trajectory
stop_repeats: 5           # [-] > 0; zero cmd_vel messages published when quitting
cmd_vel_topic: cmd_vel    # non-empty; where they go (hand_drawn.launch sets the robot's topic with hardware:=true)
robot_ns: ""              # the robot this planner drives among several (launch/multi.launch: tb3_0, ...): every topic above and executor_ns taken as a single robot's and moved into it (/tb3_1/trajectory, /tb3_1/executor, /vrpn_client_node/tb3_1/zb/pose, /tb3_1/cmd_vel); "": one robot, the names as they are
