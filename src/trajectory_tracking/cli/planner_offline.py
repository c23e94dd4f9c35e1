"""``planner --offline``: the hand-drawn planner window against the core simulator (no ROS).

The same window as ``roslaunch trajectory_tracking hand_drawn.launch``
(:class:`trajectory_tracking.planner_ui.PlannerApp`), with a backend that runs each sent
trajectory through :func:`trajectory_tracking.simulation.simulate` from the robot's current pose
and plays the result back in real time (``--time-scale`` speeds it up). For people without a
ROS install::

    planner --offline                                  # continuous (2.7), 1.5 m x 1.5 m arena
    planner --offline --controller intermittent --epsilon 0.02
    planner --offline --load city_street_tb3           # multi-segment, one space per segment

Controllers: ``--controller NAME``, any of the registry's (:mod:`trajectory_tracking.controllers.registry`;
default ``continuous``, (2.7) with the exact state); one that triggers its measurements (its
``Measures``, e.g. ``intermittent``: (4.6)/(4.7) with the policy of Chapter 4) counts triggers as
the transmissions, the others a 10 Hz motion-capture stream. Bounded smooth actuation
noise (3.1) as the simulated Burger's (``--noise-v``, ``--noise-w``).

Exit status: 0, or 2 on a bad parameter (``error: ...`` on stderr).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from trajectory_tracking.cli import common
from trajectory_tracking.controllers import registry
from trajectory_tracking.errors import TrackingError, require
from trajectory_tracking.model import BURGER, RobotLimits
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.planner import Gains
from trajectory_tracking.simulation import SimResult, simulate
from trajectory_tracking.trajectory import Trajectory

__all__ = ["SimBackend", "build_parser", "main"]

#: The offline window's default controller: (2.7) with the exact state.
DEFAULT_CONTROLLER = "continuous"

#: Motion-capture rate used to count the transmissions of a pose stream [Hz].
MOCAP_RATE_HZ = 10.0


class SimBackend:
    """Planner backend on the core simulator; duck-types :class:`trajectory_tracking.planner_ui.Backend`.

    Args:
        limits: the robot's limits and ``ℓ``.
        gains: ``k``, ``m`` of (2.8), fixed or tuned by (2.18) per trajectory.
        controller: a registry name (:data:`DEFAULT_CONTROLLER`).
        start_base: initial base-point pose ``(x_b, y_b, θ)`` [m, m, rad].
        noise: actuation noise (3.1).
        epsilon: target radius ε [m] (intermittent).
        p: margin ``p`` of (4.16) (intermittent).
        dt: simulation step [s] (the executor's command period).
        time_scale: playback speed-up (1 = real time).
        seed: noise seed (incremented per run).
        clock: time source [s] (tests pass a fake one).
    """

    def __init__(self, limits: RobotLimits = BURGER, gains: Optional[Gains] = None,
                 controller: str = DEFAULT_CONTROLLER,
                 start_base: Sequence[float] = (0.0, 0.0, 0.0), noise: Optional[NoiseModel] = None,
                 epsilon: float = 0.02, p: float = 0.25, dt: float = 1.0 / 120.0, time_scale: float = 1.0,
                 seed: int = 0, clock: Any = time.monotonic) -> None:
        require(controller in registry.NAMES, "--controller",
                f"must be one of {', '.join(registry.NAMES)}, got {controller!r}")
        require(time_scale > 0, "--time-scale", f"must be > 0, got {time_scale!r}")
        require(len(start_base) == 3, "--start", "expected X,Y,THETA")
        self.limits = limits
        self.gains = gains or Gains(k=1.0, m=0.05)
        self.controller = controller
        self._triggered = registry.get(controller).measures.triggers  # its Measures, not its name
        self.noise = noise if noise is not None else NoiseModel(0.01, 0.05, model="smooth")
        self.epsilon = epsilon
        self.p = p
        self.dt = dt
        self.time_scale = time_scale
        self.seed = seed
        self.clock = clock
        self.pose = (float(start_base[0]), float(start_base[1]), float(start_base[2]))
        self.res: Optional[SimResult] = None
        self.t0 = 0.0
        self.run_id = 0
        self.transmissions = 0
        self._tx_cum: Optional[np.ndarray] = None
        self._state = "idle"
        self._message = ""
        self._summary: Optional[Dict[str, Any]] = None
        self._stop_index: Optional[int] = None

    def send(self, traj: Trajectory) -> None:
        """Simulate ``traj`` from the current pose; the playback starts now.

        Raises:
            TrackingError: bad parameters for the simulator (message shown in the window).
        """
        k, m = self.gains.resolve(traj.speed_max, self.limits)
        kw: Dict[str, Any] = {}
        if self._triggered:
            kw = {"epsilon": self.epsilon, "p": self.p}
        self.res = simulate(traj, self.controller, l=self.limits.l, k=k, m=m, dt=self.dt,
                            start_base=self.pose, noise=self.noise, seed=self.seed + self.run_id,
                            limits=(self.limits.v_max, self.limits.w_max), **kw)
        tr = np.asarray(self.res.trigger[0], dtype=bool)
        if self._triggered:
            self._tx_cum = np.cumsum(tr)
        else:  # the stream: one mocap sample every 1/10 s
            self._tx_cum = np.floor(np.asarray(self.res.t) * MOCAP_RATE_HZ).astype(int) + 1
        self.t0 = self.clock()
        self.run_id += 1
        self._state = "running"
        self._summary = None
        self._stop_index = None
        self._message = ""

    def _index(self) -> int:
        assert self.res is not None
        if self._stop_index is not None:
            return self._stop_index
        el = (self.clock() - self.t0) * self.time_scale
        return int(min(np.searchsorted(self.res.t, el, side="right") - 1, len(self.res.t) - 1))

    def _end_run(self, i: int) -> None:
        res = self.res
        assert res is not None and self._tx_cum is not None
        e = np.asarray(res.e_norm[0, : i + 1])
        self.transmissions += int(self._tx_cum[i])
        self._summary = {"rms": float(np.sqrt(np.mean(e**2))), "max": float(np.max(e)), "final": float(e[-1]),
                         "transmissions": int(self._tx_cum[i]), "duration": float(res.t[i])}
        xb, yb = (float(v) for v in res.zb[0, i])
        self.pose = (xb, yb, float(res.theta[0, i]))
        self._state = "finished"

    def poll(self) -> Any:
        """The simulated robot and executor state now (a ``RobotState``)."""
        from trajectory_tracking.planner_ui import RobotState

        if self.res is None or self._state != "running":
            return RobotState(base_xy=self.pose[:2], theta=self.pose[2], state=self._state,
                              transmissions=self.transmissions, run_id=self.run_id, summary=self._summary,
                              message=self._message, controller=self.controller)
        res = self.res
        assert self._tx_cum is not None
        i = self._index()
        bound = None
        if res.bound is not None and bool(res.bound_valid[0]):
            bound = float(res.bound[0, i])
        xb, yb = (float(v) for v in res.zb[0, i])
        st = RobotState(base_xy=(xb, yb), theta=float(res.theta[0, i]), state="running", t=float(res.t[i]),
                        ref_xy=(float(res.zr[i, 0]), float(res.zr[i, 1])), e_norm=float(res.e_norm[0, i]),
                        bound=bound, transmissions=self.transmissions + int(self._tx_cum[i]),
                        run_id=self.run_id, controller=self.controller)
        if i >= len(res.t) - 1 or self._stop_index is not None:
            self._end_run(i)
            st.state = "finished"
            st.summary = self._summary
        return st

    def stop(self) -> None:
        """Abort a run: the robot stops where it is."""
        if self.res is not None and self._state == "running":
            self._stop_index = self._index()
            self._end_run(self._stop_index)
            self._message = "stopped"

    def close(self) -> None:
        """Nothing to release."""


def add_window_arguments(ap: argparse.ArgumentParser) -> None:
    """Arguments shared by the ROS and offline planners (the window's settings)."""
    ap.add_argument("--arena-width", type=float, default=1.5, help="arena width [m] (default 1.5)")
    ap.add_argument("--arena-height", type=float, default=1.5, help="arena height [m] (default 1.5)")
    ap.add_argument("--arena-x-min", type=float, default=None, help="left edge x [m] (default -width/2)")
    ap.add_argument("--arena-y-min", type=float, default=None, help="bottom edge y [m] (default -height/2)")
    ap.add_argument("--window", type=int, nargs=2, default=(1100, 760), metavar=("W", "H"),
                    help="window size [px]")
    ap.add_argument("--speed", type=float, default=0.05, help="initial speed [m/s] (default 0.05)")
    ap.add_argument("--speed-step", type=float, default=0.005, help="speed change per arrow [m/s]")
    ap.add_argument("--speed-min", type=float, default=0.005, help="smallest speed [m/s]")
    ap.add_argument("--ds", type=float, default=0.005, help="sample spacing along the path [m]")
    ap.add_argument("--k", type=float, default=None,
                    help="gain k [1/s] of (2.8) (default 1; tuned by (2.18) with --tune)")
    ap.add_argument("--m", type=float, default=None, help="saturation m [m] of (2.8) (default 0.05)")
    ap.add_argument("--tune", action="store_true", help="tune the missing k/m per trajectory by (2.18)")
    ap.add_argument("--v-max", type=float, default=BURGER.v_max, help="robot v_max [m/s] (Burger 0.22)")
    ap.add_argument("--w-max", type=float, default=BURGER.w_max, help="robot w_max [rad/s] (Burger 2.84)")
    ap.add_argument("--l", type=float, default=BURGER.l, help="base-point offset l [m] (Burger 0.0476)")
    ap.add_argument("--controller", default=DEFAULT_CONTROLLER, choices=registry.NAMES,
                    help=f"the registry's controller (default {DEFAULT_CONTROLLER})")
    ap.add_argument("--load", default="", metavar="FILE", help="trajectory file or shipped name (key l)")
    ap.add_argument("--save-dir", default=".", help="directory the s key saves into")
    ap.add_argument("--screenshot", default="planner.png", help="file the p key (or SIGUSR1) writes")
    ap.add_argument("--fps", type=float, default=30.0, help="frame rate [Hz]")
    ap.add_argument("--max-frames", type=int, default=None, help="quit after this many frames (tests)")


def config_from_args(a: argparse.Namespace) -> Any:
    """The :class:`~trajectory_tracking.planner_ui.PlannerConfig` of parsed arguments."""
    from trajectory_tracking.planner_ui import PlannerConfig

    k, m = a.k, a.m
    if not a.tune:
        k = 1.0 if k is None else k
        m = 0.05 if m is None else m
    limits = RobotLimits(a.v_max, a.w_max, a.l)
    return PlannerConfig(
        arena_width_m=a.arena_width, arena_height_m=a.arena_height,
        arena_x_min_m=-a.arena_width / 2 if a.arena_x_min is None else a.arena_x_min,
        arena_y_min_m=-a.arena_height / 2 if a.arena_y_min is None else a.arena_y_min,
        window_px=(int(a.window[0]), int(a.window[1])), speed_mps=a.speed, speed_step_mps=a.speed_step,
        speed_min_mps=a.speed_min, ds_m=a.ds, gains=Gains(k=k, m=m), limits=limits, controller=a.controller,
        load_file=a.load, save_dir=a.save_dir, screenshot_path=a.screenshot, fps=a.fps,
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``planner --offline`` argument parser."""
    ap = argparse.ArgumentParser(prog="planner --offline", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--offline", action="store_true", help="(this mode; accepted for the shared entry point)")
    add_window_arguments(ap)
    ap.add_argument("--start", type=common.pose_arg, default=(0.0, 0.0, 0.0), metavar="X,Y,THETA",
                    help="initial base-point pose [m, m, rad] (default 0,0,0)")
    ap.add_argument("--noise-v", type=float, default=0.01, help="actuation noise bound on v [m/s] (3.1)")
    ap.add_argument("--noise-w", type=float, default=0.05, help="actuation noise bound on w [rad/s] (3.1)")
    ap.add_argument("--epsilon", type=float, default=0.02, help="intermittent target radius [m]")
    ap.add_argument("--p", type=float, default=0.25, help="intermittent margin p of (4.16)")
    ap.add_argument("--time-scale", type=float, default=1.0, help="playback speed-up (default real time)")
    ap.add_argument("--seed", type=int, default=0, help="noise seed")
    return ap


def pygame_error() -> Any:
    """The exception class of pygame (imported late: this module imports without pygame)."""
    import pygame

    return pygame.error


def main(argv: Optional[List[str]] = None) -> int:
    """Run the offline planner window; returns the exit status."""
    a = build_parser().parse_args(argv)
    try:
        cfg = config_from_args(a)
        noise = NoiseModel(a.noise_v, a.noise_w, model="smooth")
        backend = SimBackend(cfg.limits, cfg.gains, a.controller, a.start, noise, a.epsilon, a.p,
                             time_scale=a.time_scale, seed=a.seed)
        from trajectory_tracking.planner_ui import PlannerApp, install_screenshot_signal

        try:
            app = PlannerApp(backend, cfg)
        except pygame_error() as exc:
            return common.fail(f"cannot open the window ({exc}); is DISPLAY set? (headless: Xvfb or "
                               "SDL_VIDEODRIVER=dummy)")
        install_screenshot_signal(app)
        if a.load:
            app.load(a.load)
        return app.run(max_frames=a.max_frames)
    except TrackingError as exc:
        return common.fail(str(exc))


if __name__ == "__main__":
    sys.exit(main())
