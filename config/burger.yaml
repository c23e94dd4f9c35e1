# TurtleBot3 Burger: geometry and actuator limits used by the executor (thesis Section 3.3).
# Private parameters of the executor node (trajectory_tracking.nodes.executor), loaded with
# <rosparam command="load"> inside its <node> tag.

l_m: 0.0476          # base-point offset ℓ ahead of the centroid [m], > 0 (2.2); the zb rigid body
v_max_mps: 0.22      # largest |v| [m/s], > 0 (OpenCR firmware limit); every command is clamped to it
w_max_radps: 2.84    # largest |w| [rad/s], > 0 (OpenCR firmware limit); every command is clamped to it
