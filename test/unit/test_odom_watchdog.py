"""The robot-liveness watchdog in closed loop: the odometry silent -> zero, the reference held.

The pure executor on a kinematic unicycle (2.1): the motion capture keeps seeing the robot while
its odometry stops arriving and, as over a cut link, the commands stop reaching it. Every
controller that measures a position goes through the same path (no controller named here but in
the parametrisation).
"""

import math

import pytest

from trajectory_tracking.controllers import registry
from trajectory_tracking.executor import Executor, ExecutorParams
from trajectory_tracking.trajectory import Trajectory

RATE_HZ = 120.0
ODOM_TIMEOUT_S = 0.5
SPEED_MPS = 0.1
CUT = (6.0, 9.0)  # [s] the odometry silent and the commands lost
TAU_HOLD_TOL_S = 1e-9  # the reference time does not move at all while held
RESUME_TAU_STEP_S = 2.0 / RATE_HZ  # at the return, τ moves on by at most a tick or two
RESUME_WITHIN_S = 0.1  # a non-zero command this soon after the first odometry back
ERROR_BEFORE_M = 0.01  # tracking before the cut
CLOSED_LOOP = [n for n in registry.names() if registry.get(n).measures.position]


def _line(duration_s=20.0):
    t = [i * 0.1 for i in range(round(duration_s / 0.1) + 1)]
    return Trajectory.from_arrays(t, [(SPEED_MPS * ti, 0.0) for ti in t], source="line")


class Robot:
    """A unicycle (2.1) whose base point starts on the reference; it executes what reaches it."""

    def __init__(self, l_m):
        self.l = l_m
        self.x, self.y, self.th = -l_m, 0.0, 0.0

    def step(self, v, w, dt):
        self.x += v * math.cos(self.th) * dt
        self.y += v * math.sin(self.th) * dt
        self.th += w * dt

    @property
    def zb(self):
        return (self.x + self.l * math.cos(self.th), self.y + self.l * math.sin(self.th))

    @property
    def quat(self):
        return (0.0, 0.0, math.sin(self.th / 2), math.cos(self.th / 2))


def _run(controller, watchdog=True, odom=True, t_end=14.0):
    """Run a line with a cut over ``CUT``; returns the executor and ``(t, cmd, ‖z_r − z_b‖)`` per tick."""
    ex = Executor(ExecutorParams(controller=controller, odom_timeout_s=ODOM_TIMEOUT_S,
                                 odom_watchdog=watchdog), _line())
    robot = Robot(ex.params.l_m)
    out = []
    dt = 1.0 / RATE_HZ
    for i in range(round(t_end * RATE_HZ)):
        t = i * dt
        cut = CUT[0] <= t < CUT[1]
        if odom and not cut and i % 12 == 0:  # 10 Hz odometry (robot_sim: 100 Hz)
            ex.on_beat("odom", t)
        if i % 12 == 0:  # 10 Hz mocap: sees the robot through the cut
            ex.on_pose(t, t, robot.zb, robot.quat)
        cmd = ex.command(t)
        if not cut:
            robot.step(cmd.v, cmd.w, dt)
        ref = (SPEED_MPS * cmd.t, 0.0) if cmd.t is not None else (0.0, 0.0)
        out.append((t, cmd, math.hypot(ref[0] - robot.zb[0], ref[1] - robot.zb[1])))
    return ex, out


@pytest.mark.parametrize("controller", CLOSED_LOOP)
def test_silent_odometry_stops_holds_the_reference_and_resumes(controller):
    ex, out = _run(controller)
    last_odom = max(i * 12 / RATE_HZ for i in range(200) if i * 12 / RATE_HZ < CUT[0])
    before = [e for t, _, e in out if CUT[0] - 2.0 <= t < CUT[0]]
    assert max(before) < ERROR_BEFORE_M, f"{controller}: not tracking before the cut"
    silent = [(t, c) for t, c, _ in out if last_odom < t < CUT[1]]
    first_zero = next(t for t, c in silent if c.v == 0.0 and c.w == 0.0)
    assert last_odom + ODOM_TIMEOUT_S < first_zero <= last_odom + ODOM_TIMEOUT_S + 1.0 / RATE_HZ + 1e-9
    held = [c for t, c in silent if t >= first_zero]
    assert all(c.v == 0.0 and c.w == 0.0 and c.state == "stale_pose" for c in held)
    assert max(c.t for c in held) - min(c.t for c in held) <= TAU_HOLD_TOL_S
    back = [(t, c) for t, c, _ in out if t >= CUT[1]]
    t_move = next(t for t, c in back if c.v != 0.0 or c.w != 0.0)
    assert t_move - CUT[1] <= RESUME_WITHIN_S
    moving = next(c for t, c in back if t >= t_move)
    assert 0.0 <= moving.t - held[-1].t <= RESUME_TAU_STEP_S
    st = ex.status(out[-1][0])
    assert st["odom_state"] == "alive" and st["odom_dead_events"] == 1 and st["state"] == "running"
    lines = [line for line in ex.pop_log() if "no odom" in line]
    assert len(lines) == 1 and "odom_timeout_s = 0.5" in lines[0] and "reference time held at t =" in lines[0]


@pytest.mark.parametrize("controller", CLOSED_LOOP)
def test_the_error_after_the_return_is_what_the_timeout_let_run(controller):
    """Held: the robot is behind by at most speed x (odom_timeout_s + a tick); not held: by the cut."""
    _, on = _run(controller)
    _, off = _run(controller, watchdog=False)
    peak_on = max(e for t, _, e in on if t >= CUT[0])
    peak_off = max(e for t, _, e in off if t >= CUT[0])
    allowed = SPEED_MPS * (ODOM_TIMEOUT_S + 0.1) + ERROR_BEFORE_M
    assert peak_on <= allowed, f"{controller}: {peak_on:.3f} m after the return (allowed {allowed:.3f} m)"
    assert peak_off > SPEED_MPS * (CUT[1] - CUT[0]) * 0.8, f"{controller}: off should fall behind by the cut"


def test_off_or_without_odometry_the_closed_loop_is_not_watched():
    for kwargs in ({"watchdog": False}, {"odom": False}):
        ex, out = _run("robust", **kwargs)
        during = [c for t, c, _ in out if CUT[0] + ODOM_TIMEOUT_S + 0.1 <= t < CUT[1]]
        assert all(c.state == "running" for c in during), kwargs
        st = ex.status(out[-1][0])
        assert st["odom_state"] == ("off" if not kwargs.get("watchdog", True) else "unarmed")
        assert st["odom_dead_events"] == 0


def test_bad_value_is_one_error_naming_the_parameter():
    from trajectory_tracking.errors import ParameterError

    with pytest.raises(ParameterError, match="odom_watchdog"):
        ExecutorParams.from_mapping({"odom_watchdog": "yes"})
