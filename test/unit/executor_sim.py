"""The executor tests' robot: an exact-arc unicycle with a delayed 10 Hz mocap playing the graph.

Shared by test_executor*.py and the other executor tests (run control, bag replay, estimators):
``circle`` (a reference circle, optionally two segments), ``start_pose``, ``Sim`` and ``make``.
"""

from __future__ import annotations

import math
from typing import List, Optional, Tuple

import numpy as np

from trajectory_tracking.executor import Command, Executor, ExecutorParams, propagate_unicycle
from trajectory_tracking.trajectory import Trajectory

L = 0.0476
RATE = 120.0


def circle(duration: float = 20.0, radius: float = 0.5, speed: float = 0.07, dt: float = 0.05,
           segment_split: Optional[float] = None) -> Trajectory:
    t = np.arange(0.0, duration + 1e-9, dt)
    s = speed * t / radius
    xy = np.stack([radius * np.cos(s), radius * np.sin(s)], axis=1)
    seg = None
    if segment_split is not None:
        seg = (t > segment_split).astype(int)
        # the stop between the segments: hold a moment
        t = t + np.where(seg > 0, 0.5, 0.0)
    return Trajectory.from_arrays(t, xy, seg, source="test circle")


def start_pose(traj: Trajectory, dx: float = 0.0, dth: float = 0.0) -> Tuple[float, float, float]:
    v0 = traj.velocity()[0]
    th = math.atan2(v0[1], v0[0]) + dth
    zb = traj.xy[0] + np.array([dx, 0.0])
    return float(zb[0] - L * math.cos(th)), float(zb[1] - L * math.sin(th)), th


class Sim:
    """Exact-arc unicycle, 10 Hz mocap with delay, commands at 120 Hz."""

    def __init__(self, ex: Executor, state: Tuple[float, float, float], delay: float = 0.0,
                 mocap_hz: float = 10.0, noise: Tuple[float, float] = (0.0, 0.0), seed: int = 0,
                 on_request: bool = False, rate: float = RATE, t0: float = 1000.0) -> None:
        self.ex = ex
        self.rate = rate
        self.x, self.y, self.th = state
        self.delay = delay
        self.mocap_period = 1.0 / mocap_hz
        self.noise = noise
        self.rng = np.random.default_rng(seed)
        self.on_request = on_request
        self.requested = False
        self.t = t0  # arbitrary clock origin
        self.next_mocap = self.t
        self.queue: List[Tuple[float, float, Tuple[float, float], float, Tuple[float, float]]] = []
        self.cmds: List[Tuple[float, Command]] = []
        self.deliver = True
        self.transmissions = 0

    def zb(self) -> Tuple[float, float]:
        return self.x + L * math.cos(self.th), self.y + L * math.sin(self.th)

    def run(self, duration: float, until_state: Optional[str] = None) -> None:
        end = self.t + duration
        h = 1.0 / self.rate
        while self.t < end - 1e-12:
            while self.t >= self.next_mocap - 1e-9:
                if self.deliver and (not self.on_request or self.requested):
                    self.queue.append((self.next_mocap + self.delay, self.next_mocap, self.zb(), self.th,
                                       (self.x, self.y)))
                    self.requested = False
                    self.transmissions += 1
                self.next_mocap += self.mocap_period
            for item in [q for q in self.queue if q[0] <= self.t + 1e-9]:
                self.queue.remove(item)
                self.ex.on_pose(item[1], self.t, item[2], item[3])
                self.ex.on_zc_pose(item[1], self.t, item[4])
            cmd = self.ex.command(self.t)
            assert self.ex.counters.internal_errors == 0, self.ex.log
            self.cmds.append((self.t, cmd))
            if cmd.request:
                self.requested = True
            if until_state is not None and cmd.state == until_state:
                return
            nv = self.noise[0] * math.sin(1.3 * self.t)
            nw = self.noise[1] * math.sin(0.7 * self.t + 1.0)
            moving = cmd.v != 0.0 or cmd.w != 0.0
            v, w = cmd.v + (nv if moving else 0.0), cmd.w + (nw if moving else 0.0)
            self.x, self.y, self.th = propagate_unicycle((self.x, self.y, self.th), 0.0, h, [(0.0, v, w)])
            self.t += h


def make(controller: str = "robust", traj: Optional[Trajectory] = None, **kw: object) -> Executor:
    params = ExecutorParams.from_mapping({"controller": controller, **kw})
    return Executor(params, traj if traj is not None else circle())
