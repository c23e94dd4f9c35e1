# TurtleBot3 Burger: geometry and actuator limits used by the executor (thesis Section 3.3);
# equal to trajectory_tracking.model.BURGER (test/unit/test_config_reference.py checks it).
# Private parameters of the executor node (trajectory_tracking.nodes.executor), loaded with
# <rosparam command="load"> inside its <node> tag, before config/executor.yaml.
# robot_sim's calibrated Burger (dead time, wheel dynamics, fitted on the thesis' hardware run CSV)
# is robot_sim's, not the executor's: config/burger_model.yaml (sim.launch model:=burger).
# Line format (as in every config/*.yaml): name: default   # [unit] range; meaning

l_m: 0.0476          # [m] > 0; base-point offset ℓ ahead of the centroid (2.2); the zb rigid body
v_max_mps: 0.22      # [m/s] > 0; largest |v| (OpenCR firmware limit); every command is clamped to it
w_max_radps: 2.84    # [rad/s] > 0; largest |w| (OpenCR firmware limit); every command is clamped to it
