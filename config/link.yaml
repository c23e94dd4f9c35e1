# link: the imperfect channel mocap -> executor (trajectory_tracking.nodes.link).
# Publishes link/zb/pose, link/zc/pose (original header stamps) and link/transmissions.

mode: stream              # stream (every sample, delayed, maybe dropped) | on_request (latest
                          # sample only when a std_msgs/Header arrives on link/request)
delay_s: 0.0              # fixed delay [s]
jitter_s: 0.0             # extra delay, uniform in [0, jitter_s] [s] (order is preserved)
drop_probability: 0.0     # loss probability per message (stream) or per reply (on_request)
seed: 2                   # seed of jitter and drops; -1 = from the OS
zb_topic: /vrpn_client_node/zb/pose
zc_topic: /vrpn_client_node/zc/pose
transmissions_rate_hz: 1.0  # periodic republication of the count [Hz] (also on every delivery)
