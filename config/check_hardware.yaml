# check_hardware: the checks hardware.launch runs first (trajectory_tracking.nodes.check_hardware).
# Every private parameter of the node; hardware.launch loads this file, then sets all three from
# its args. The code declares the same names and defaults (trajectory_tracking.params; checked by
# test/unit/test_config_reference.py).
# Line format: name: default   # [unit] range; meaning

vrpn: true          # whether this launch starts vrpn_client_ros (then it must be installed and server set)
server: ""          # VRPN server host (Motive's machine); required when vrpn is true
controller: robust  # open_loop | continuous | robust | intermittent | kanayama | pure_pursuit | mpc; the executor's controller; only one that measures the position is allowed on the robot (not open_loop)
