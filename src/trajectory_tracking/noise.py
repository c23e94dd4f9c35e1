"""Bounded actuation noise models (3.1), vectorized over Monte Carlo trials.

The robot executes ``v + n_v`` and ``w + n_w`` with ``|n_v| <= n̄_v`` and ``|n_w| <= n̄_w`` (3.1).
A :class:`NoiseModel` draws, once per simulation, *unit* noise ``ξ_v, ξ_w ∈ [-1, 1]`` of shape
``(trials, steps)`` from a seeded :class:`numpy.random.Generator`; the simulator scales it per
step according to ``relative_to``:

- ``"absolute"``: ``n_v = a ξ_v`` [m/s], ``n_w = b ξ_w`` [rad/s];
- ``"reference"``: ``n_v = a v_r(t) ξ_v``, ``n_w = b w_r(t) ξ_w`` with ``w_r = v_r / ℓ``
  (Experiments 3 and 6: ``n̄_v = 0.5 v_r``, ``n̄_w = 0.5 w_r``);
- ``"command"``: the noise multiplies the commanded velocity, ``n_v = a ξ_v v``,
  ``n_w = b ξ_w w`` (Experiment 4: ``n_w`` uniform in ``±n`` and ``n_v`` in ``±n/5`` of the command).

Shapes of the unit noise:

- ``"uniform"``: independent ``U(-1, 1)`` every step (the thesis' noise);
- ``"smooth"``: a random-phase sum of ``n_components`` sinusoids with weights summing to 1,
  ``ξ(t) = Σ_i a_i sin(ω_i t + φ_i)``, ``Σ a_i = 1``, hence ``|ξ| <= 1`` by the triangle
  inequality: bounded by construction, and smooth in time (frequencies below ``f_max_hz``).

:meth:`NoiseModel.bounds` gives the scalar bounds ``n̄_v, n̄_w`` that the guarantees (3.8),
(4.14) and Lemma 9 need.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from trajectory_tracking.errors import require
from trajectory_tracking.model import check_l

NOISE_MODELS = ("uniform", "smooth")
"""Shapes of the unit noise in time."""

RELATIVE_TO = ("absolute", "reference", "command")
"""What the magnitudes ``a`` (on ``v``) and ``b`` (on ``w``) are relative to."""

SMOOTH_COMPONENTS = 4
"""Default number of sinusoids in the smooth model."""

SMOOTH_F_MIN_HZ = 0.05
"""Default lowest frequency of the smooth model [Hz]."""

SMOOTH_F_MAX_HZ = 1.0
"""Default highest frequency of the smooth model [Hz]."""


@dataclass(frozen=True)
class NoiseModel:
    """A bounded actuation-noise model (3.1).

    Attributes:
        a: magnitude on ``v``: [m/s] when ``relative_to == "absolute"``, else a fraction
            (of ``v_r`` or of the commanded ``v``).
        b: magnitude on ``w``: [rad/s] when absolute, else a fraction (of ``w_r = v_r/ℓ`` or
            of the commanded ``w``).
        model: ``"uniform"`` (i.i.d. per step) or ``"smooth"`` (sum of random-phase sinusoids).
        relative_to: ``"absolute"``, ``"reference"`` or ``"command"``.
        n_components: number of sinusoids of the smooth model.
        f_min_hz: lowest frequency of the smooth model [Hz].
        f_max_hz: highest frequency of the smooth model [Hz].
    """

    a: float = 0.0
    b: float = 0.0
    model: str = "uniform"
    relative_to: str = "absolute"
    n_components: int = SMOOTH_COMPONENTS
    f_min_hz: float = SMOOTH_F_MIN_HZ
    f_max_hz: float = SMOOTH_F_MAX_HZ

    def __post_init__(self) -> None:
        """Validate the parameters (raises :class:`~trajectory_tracking.errors.ParameterError`)."""
        require(bool(np.isfinite(self.a)) and self.a >= 0, "--noise-v", f"must be >= 0, got {self.a}")
        require(bool(np.isfinite(self.b)) and self.b >= 0, "--noise-w", f"must be >= 0, got {self.b}")
        require(self.model in NOISE_MODELS, "--noise-model",
                f"must be one of {', '.join(NOISE_MODELS)}, got {self.model!r}")
        require(self.relative_to in RELATIVE_TO, "--noise-relative-to",
                f"must be one of {', '.join(RELATIVE_TO)}, got {self.relative_to!r}")
        require(self.n_components >= 1, "n_components", f"must be >= 1, got {self.n_components}")
        require(0 < self.f_min_hz <= self.f_max_hz, "f_min_hz/f_max_hz",
                f"need 0 < f_min <= f_max, got {self.f_min_hz}, {self.f_max_hz}")

    @property
    def is_zero(self) -> bool:
        """True when the model adds no noise."""
        return self.a == 0.0 and self.b == 0.0

    def unit(self, rng: np.random.Generator, trials: int, steps: int, h: float
             ) -> Tuple[np.ndarray, np.ndarray]:
        """Draw unit noise ``ξ_v, ξ_w ∈ [-1, 1]``, each shaped ``(trials, steps)``.

        Args:
            rng: seeded generator.
            trials: number of Monte Carlo trials.
            steps: number of time steps.
            h: time step [s] (used by the smooth model).

        Returns:
            ``(ξ_v, ξ_w)``; zeros when the model is zero (no random draws then).
        """
        if self.is_zero:
            z = np.zeros((trials, steps))
            return z, z.copy()
        if self.model == "uniform":
            xi = rng.uniform(-1.0, 1.0, size=(2, trials, steps))
            return xi[0], xi[1]
        return smooth_unit_noise(rng, trials, steps, h, self.n_components, self.f_min_hz, self.f_max_hz)

    def scale(self, xi_v: np.ndarray, xi_w: np.ndarray, v_r: np.ndarray, l: float  # noqa: E741
              ) -> Tuple[np.ndarray, np.ndarray]:
        """Turn unit noise into additive noise for the ``absolute`` and ``reference`` modes (3.1).

        Args:
            xi_v: unit noise on ``v``, shape ``(trials, steps)``.
            xi_w: unit noise on ``w``, same shape.
            v_r: reference speed per step [m/s], shape ``(steps,)``.
            l: base-point distance ℓ [m], ``> 0`` (else ParameterError).

        Returns:
            ``(n_v, n_w)`` [m/s, rad/s], same shapes. For ``"command"`` this returns the
            *multipliers* ``a ξ_v`` and ``b ξ_w``; the simulator multiplies by the command.
        """
        check_l(l)
        if self.relative_to == "reference":
            return self.a * v_r * xi_v, self.b * (v_r / l) * xi_w
        return self.a * xi_v, self.b * xi_w

    def bounds(self, v_r_max: float, l: float,  # noqa: E741
               v_cmd_max: Optional[float] = None, w_cmd_max: Optional[float] = None) -> Tuple[float, float]:
        """Scalar bounds ``n̄_v`` [m/s], ``n̄_w`` [rad/s] of (3.1) valid over the whole run.

        Args:
            v_r_max: largest reference speed of the trajectory [m/s].
            l: base-point distance ℓ [m], ``> 0`` (else ParameterError) (``w_r = v_r / ℓ``).
            v_cmd_max: a priori bound of the commanded ``|v|`` (needed for ``"command"``).
            w_cmd_max: a priori bound of the commanded ``|w|`` (needed for ``"command"``).

        Returns:
            ``(n̄_v, n̄_w)``.
        """
        check_l(l)
        if self.relative_to == "absolute":
            return float(self.a), float(self.b)
        if self.relative_to == "reference":
            return float(self.a * v_r_max), float(self.b * v_r_max / l)
        require(v_cmd_max is not None and w_cmd_max is not None, "v_cmd_max/w_cmd_max",
                "command-relative noise needs a priori bounds of the commanded velocity")
        assert v_cmd_max is not None and w_cmd_max is not None
        return float(self.a * v_cmd_max), float(self.b * w_cmd_max)

    def bounds_per_step(self, v_r: np.ndarray, l: float) -> Tuple[np.ndarray, np.ndarray]:  # noqa: E741
        """Per-step bounds ``n̄_v(t)``, ``n̄_w(t)`` of (3.1) for the ``absolute``/``reference`` modes.

        Args:
            v_r: reference speed per step [m/s], shape ``(steps,)``.
            l: base-point distance ℓ [m], ``> 0`` (else ParameterError).

        Returns:
            Two arrays shaped like ``v_r``.
        """
        check_l(l)
        ones = np.ones_like(np.asarray(v_r, dtype=float))
        if self.relative_to == "reference":
            return self.a * v_r * ones, self.b * v_r / l * ones
        return self.a * ones, self.b * ones

    def describe(self) -> str:
        """One-line human description, e.g. ``"uniform, n_v = 0.5 v_r, n_w = 0.5 w_r"``."""
        if self.is_zero:
            return "none"
        if self.relative_to == "absolute":
            return f"{self.model}, |n_v| <= {self.a:g} m/s, |n_w| <= {self.b:g} rad/s"
        if self.relative_to == "reference":
            return f"{self.model}, |n_v| <= {self.a:g} v_r, |n_w| <= {self.b:g} w_r"
        return f"{self.model}, |n_v| <= {self.a:g} |v|, |n_w| <= {self.b:g} |w| (of the command)"


NO_NOISE = NoiseModel()
"""The noiseless model."""


def smooth_unit_noise(rng: np.random.Generator, trials: int, steps: int, h: float,
                      n_components: int = SMOOTH_COMPONENTS, f_min_hz: float = SMOOTH_F_MIN_HZ,
                      f_max_hz: float = SMOOTH_F_MAX_HZ) -> Tuple[np.ndarray, np.ndarray]:
    """Smooth bounded unit noise: ``ξ(t) = Σ_i a_i sin(2π f_i t + φ_i)`` with ``Σ a_i = 1``.

    ``|ξ(t)| <= Σ a_i |sin(.)| <= 1`` for every ``t`` (triangle inequality), so the scaled noise
    obeys the bound of (3.1) exactly; the weights ``a_i`` are random (Dirichlet(1, ..., 1)),
    the frequencies uniform in ``[f_min_hz, f_max_hz]``, the phases uniform in ``[0, 2π)``.

    Args:
        rng: seeded generator.
        trials: number of trials.
        steps: number of steps.
        h: time step [s].
        n_components: number of sinusoids.
        f_min_hz: lowest frequency [Hz].
        f_max_hz: highest frequency [Hz].

    Returns:
        ``(ξ_v, ξ_w)``, each ``(trials, steps)`` with values in ``[-1, 1]``.
    """
    t = np.arange(steps) * h
    out = []
    for _ in range(2):
        w = rng.dirichlet(np.ones(n_components), size=trials)  # (trials, K), rows sum to 1
        f = rng.uniform(f_min_hz, f_max_hz, size=(trials, n_components))
        ph = rng.uniform(0.0, 2.0 * np.pi, size=(trials, n_components))
        xi = np.zeros((trials, steps))
        for i in range(n_components):
            xi += w[:, i:i + 1] * np.sin(2.0 * np.pi * f[:, i:i + 1] * t + ph[:, i:i + 1])
        out.append(np.clip(xi, -1.0, 1.0))  # clip only guards float rounding of Σ a_i = 1
    return out[0], out[1]
