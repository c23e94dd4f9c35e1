# wait_nodes: exits once every watched node has exited (trajectory_tracking.nodes.wait_nodes);
# launch/multi.launch starts it required, watching its executors, so the launch ends with the
# last one. Every private parameter of the node; the code declares the same names, defaults and
# ranges (trajectory_tracking.params; checked by test/unit/test_config_reference.py).
# Line format: name: default   # [unit] range; meaning   ([-]: dimensionless)

nodes: ""                 # the node names, space separated (multi.launch: /tb3_0/executor ...); "": refused
poll_s: 0.5               # [s] > 0; how often the master and the nodes are asked (wall clock)
start_timeout_s: 60.0     # [s] > 0; a node not seen alive this long after the start counts as exited (it failed before registering)
