# link: the imperfect channel mocap -> executor (trajectory_tracking.nodes.link). Every private
# parameter of the node; loaded by robot.launch (sim.launch, multi.launch) and hardware.launch,
# whose args override some. The
# code declares the same names, defaults and ranges (trajectory_tracking.params; checked by
# test/unit/test_config_reference.py).
# Publishes link/zb/pose, link/zc/pose (original header stamps), link/heartbeat and link/transmissions.
# Line format: name: default   # [unit] range; meaning   ([-]: dimensionless)

mode: auto                # auto | stream | on_request; auto: the mode the controller needs (on_request when its Measures trigger, else stream); stream: every sample, delayed, maybe dropped; on_request: the latest sample only when a std_msgs/Header arrives on link/request
controller: robust        # open_loop | continuous | robust | intermittent | kanayama | pure_pursuit | mpc; the executor's controller (the launch files pass the same), which mode auto resolves from
delay_s: 0.0              # [s] >= 0; fixed delay δ
jitter_s: 0.0             # [s] >= 0; extra delay, uniform in [0, jitter_s] (order is preserved)
drop_probability: 0.0     # [-] in [0, 1]; loss probability per message (stream) or per reply (on_request)
heartbeat: true           # publish link/heartbeat (std_msgs/UInt32, sequence number) at heartbeat_rate_hz through the same delay/jitter/drop model as the poses, in both modes (the intermittent executor's dead-link watchdog); not counted in the transmissions
heartbeat_rate_hz: 5.0    # [Hz] > 0; heartbeat rate (8 bytes per message on the wire: 4-byte TCPROS length + UInt32)
seed: 2                   # [-] >= -1; seed of jitter and drops; -1: from the OS
zb_topic: /vrpn_client_node/zb/pose  # non-empty; raw base-point poses
zc_topic: /vrpn_client_node/zc/pose  # non-empty; raw centroid poses
transmissions_rate_hz: 1.0  # [Hz] > 0; periodic republication of the count (also on every delivery)
