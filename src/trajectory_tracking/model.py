"""Differential-drive robot model of the thesis, Chapter 2 (pure numpy, no ROS).

State ``[x, y, θ]`` of the centroid and heading, inputs linear ``v`` [m/s] and angular ``w``
[rad/s]. The tracked point is the *base point* ``z_b``, a distance ``l`` [m] ahead of the
centroid (2.2). All functions broadcast: ``theta`` has shape ``(...,)``, points and vectors
shape ``(..., 2)``, states shape ``(..., 3)``, matrices shape ``(..., 2, 2)``; scalars work
too. The 2x2 inverse is the closed form (``det J = l``), never ``np.linalg.inv``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectory_tracking.errors import require

__all__ = [
    "BURGER",
    "RobotLimits",
    "base_point",
    "base_point_velocity",
    "centroid_from_base",
    "check_l",
    "clamp_command",
    "jacobian",
    "jacobian_inv",
    "jacobian_inv_apply",
    "unicycle_rhs",
    "wrap_angle",
]

FloatArray = NDArray[np.float64]


def check_l(l: ArrayLike) -> None:  # noqa: E741  (thesis name)
    """Validate the base-point offset ``l`` (2.2).

    Args:
        l: base-point offset [m], scalar or array.

    Raises:
        ParameterError: unless every ``l`` is finite and ``> 0`` (``det J(θ) = l``, (2.6)).
    """
    la = np.asarray(l, dtype=float)
    require(
        bool(np.all(np.isfinite(la)) and np.all(la > 0.0)),
        "l",
        f"must be > 0 (J(θ) is singular at l = 0), got {l!r}",
    )


def wrap_angle(angle: ArrayLike) -> Any:
    """Wrap angles to ``[-π, π)``.

    Args:
        angle: angles [rad], any shape.

    Returns:
        The wrapped angles, same shape (a numpy scalar for scalar input).
    """
    a = np.asarray(angle, dtype=float)
    return (np.mod(a + math.pi, 2.0 * math.pi) - math.pi)[()]


def unicycle_rhs(state: ArrayLike, v: ArrayLike, w: ArrayLike) -> FloatArray:
    """Right-hand side of the unicycle kinematics (2.1).

    ``ẋ = v cos θ``, ``ẏ = v sin θ``, ``θ̇ = w``.

    Args:
        state: ``[x, y, θ]`` of the centroid, shape ``(..., 3)`` [m, m, rad].
        v: linear velocity [m/s], shape ``(...)`` (broadcast).
        w: angular velocity [rad/s], shape ``(...)`` (broadcast).

    Returns:
        ``[ẋ, ẏ, θ̇]``, shape ``(..., 3)``.
    """
    s = np.asarray(state, dtype=float)
    th = s[..., 2]
    va = np.asarray(v, dtype=float)
    wa = np.asarray(w, dtype=float)
    shape = np.broadcast(th, va, wa).shape
    out = np.empty((*shape, 3))
    out[..., 0] = va * np.cos(th)
    out[..., 1] = va * np.sin(th)
    out[..., 2] = wa
    return out


def _offset_point(x: ArrayLike, y: ArrayLike, theta: ArrayLike, d: float) -> FloatArray:
    """``[x + d cos θ, y + d sin θ]``, shape ``(..., 2)``: (2.2) with ``d = l``, its inverse ``d = −l``."""
    th = np.asarray(theta, dtype=float)
    px = np.asarray(x, dtype=float) + d * np.cos(th)
    py = np.asarray(y, dtype=float) + d * np.sin(th)
    return np.stack(np.broadcast_arrays(px, py), axis=-1)


def base_point(xc: ArrayLike, yc: ArrayLike, theta: ArrayLike, l: float) -> FloatArray:  # noqa: E741
    """Base point ``z_b = [x + l cos θ, y + l sin θ]`` (2.2).

    Args:
        xc: centroid x [m], shape ``(...)``.
        yc: centroid y [m], shape ``(...)``.
        theta: heading [rad], shape ``(...)``.
        l: base-point offset [m], ``> 0``.

    Returns:
        ``z_b``, shape ``(..., 2)``.
    """
    check_l(l)
    return _offset_point(xc, yc, theta, l)


def centroid_from_base(xb: ArrayLike, yb: ArrayLike, theta: ArrayLike, l: float) -> FloatArray:  # noqa: E741
    """Centroid from the base point, the inverse of (2.2): ``[x_b − l cos θ, y_b − l sin θ]``.

    Args:
        xb: base point x [m], shape ``(...)``.
        yb: base point y [m], shape ``(...)``.
        theta: heading [rad], shape ``(...)``.
        l: base-point offset [m], ``> 0``.

    Returns:
        The centroid ``[x, y]``, shape ``(..., 2)``.
    """
    check_l(l)
    return _offset_point(xb, yb, theta, -l)


def _matrix_2x2(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> FloatArray:
    """``[[a, b], [c, d]]`` per element, shape ``(..., 2, 2)``."""
    a, b, c, d = np.broadcast_arrays(a, b, c, d)
    out = np.empty((*a.shape, 2, 2))
    out[..., 0, 0] = a
    out[..., 0, 1] = b
    out[..., 1, 0] = c
    out[..., 1, 1] = d
    return out


def jacobian(theta: ArrayLike, l: float) -> FloatArray:  # noqa: E741
    """``J(θ) = [[cos θ, −l sin θ], [sin θ, l cos θ]]`` (2.3), (2.6); ``det J = l``.

    Args:
        theta: heading [rad], shape ``(...)``.
        l: base-point offset [m], ``> 0``.

    Returns:
        ``J(θ)``, shape ``(..., 2, 2)``.
    """
    check_l(l)
    th = np.asarray(theta, dtype=float)
    c, s = np.cos(th), np.sin(th)
    return _matrix_2x2(c, -l * s, s, l * c)


def jacobian_inv(theta: ArrayLike, l: float) -> FloatArray:  # noqa: E741
    """Closed-form ``J(θ)⁻¹ = [[cos θ, sin θ], [−sin θ / l, cos θ / l]]`` (inverse of (2.6)).

    Args:
        theta: heading [rad], shape ``(...)``.
        l: base-point offset [m], ``> 0`` (``J`` is singular at ``l = 0``).

    Returns:
        ``J(θ)⁻¹``, shape ``(..., 2, 2)``.
    """
    check_l(l)
    th = np.asarray(theta, dtype=float)
    c, s = np.cos(th), np.sin(th)
    return _matrix_2x2(c, s, -s / l, c / l)


def jacobian_inv_apply(theta: ArrayLike, l: float, ux: ArrayLike, uy: ArrayLike) -> Tuple[Any, Any]:  # noqa: E741
    """``[v, w]ᵀ = J(θ)⁻¹ [u_x, u_y]ᵀ`` with the closed-form inverse of (2.6), no matrix formed.

    The input map of (2.7), (3.2) and (4.6)/(4.8): ``v = cos θ u_x + sin θ u_y``,
    ``w = (cos θ u_y − sin θ u_x) / l``.

    Args:
        theta: heading (or its estimate) [rad], shape ``(...)``.
        l: base-point offset [m], ``> 0``.
        ux: desired base-point velocity, x [m/s], shape ``(...)`` (broadcast).
        uy: desired base-point velocity, y [m/s], shape ``(...)``.

    Returns:
        ``(v, w)`` [m/s, rad/s], the broadcast shape.
    """
    check_l(l)
    th = np.asarray(theta, dtype=float)
    c, s = np.cos(th), np.sin(th)
    x = np.asarray(ux, dtype=float)
    y = np.asarray(uy, dtype=float)
    return c * x + s * y, (c * y - s * x) / l


def base_point_velocity(theta: ArrayLike, v: ArrayLike, w: ArrayLike, l: float) -> FloatArray:  # noqa: E741
    """``ż_b = J(θ) [v, w]ᵀ`` (2.3).

    Args:
        theta: heading [rad], shape ``(...)``.
        v: linear velocity [m/s], shape ``(...)``.
        w: angular velocity [rad/s], shape ``(...)``.
        l: base-point offset [m], ``> 0``.

    Returns:
        ``ż_b`` [m/s], shape ``(..., 2)``.
    """
    check_l(l)
    th = np.asarray(theta, dtype=float)
    va = np.asarray(v, dtype=float)
    wa = np.asarray(w, dtype=float)
    c = np.cos(th)
    s = np.sin(th)
    x = va * c - l * wa * s
    y = va * s + l * wa * c
    return np.stack(np.broadcast_arrays(x, y), axis=-1)


@dataclass(frozen=True)
class RobotLimits:
    """Actuator limits and geometry of a robot (used by (2.18) and the safety clamp).

    Attributes:
        v_max: largest ``|v|`` [m/s], ``> 0``.
        w_max: largest ``|w|`` [rad/s], ``> 0``.
        l: base-point offset [m], ``> 0`` (2.2).
    """

    v_max: float
    w_max: float
    l: float  # noqa: E741

    def __post_init__(self) -> None:
        """Validate the fields.

        Raises:
            ParameterError: ``l``, ``v_max`` or ``w_max`` not finite and ``> 0``.
        """
        check_l(self.l)
        require(math.isfinite(self.v_max) and self.v_max > 0.0, "v_max", f"must be > 0, got {self.v_max!r}")
        require(math.isfinite(self.w_max) and self.w_max > 0.0, "w_max", f"must be > 0, got {self.w_max!r}")


#: TurtleBot3 Burger (thesis Section 3.3).
BURGER = RobotLimits(v_max=0.22, w_max=2.84, l=0.0476)


def clamp_command(v: ArrayLike, w: ArrayLike, limits: RobotLimits) -> Tuple[Any, Any]:
    """Safety clamp: saturate ``(v, w)`` to the limits; NaN/±Inf become 0.

    The output is always finite with ``|v| ≤ v_max`` and ``|w| ≤ w_max`` (a non-finite
    command means something upstream broke, so the safe action is to stop, not to saturate).

    Args:
        v: linear velocity command [m/s], any shape.
        w: angular velocity command [rad/s], any shape.
        limits: the robot's limits.

    Returns:
        ``(v, w)`` clamped, as float arrays of the input shapes (numpy scalars for scalars).
    """
    va = np.asarray(v, dtype=float)
    wa = np.asarray(w, dtype=float)
    va = np.clip(np.where(np.isfinite(va), va, 0.0), -limits.v_max, limits.v_max)
    wa = np.clip(np.where(np.isfinite(wa), wa, 0.0), -limits.w_max, limits.w_max)
    return va[()], wa[()]
