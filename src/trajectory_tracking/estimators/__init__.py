"""Pose estimators: stamped (late, out-of-order, missing) poses and commands in, (x, y, θ) out.

The interface is :mod:`.base`, the only list of names :mod:`.registry`; one module per estimator.
"""
