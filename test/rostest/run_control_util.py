"""Helpers of the run-control rostests (``stop.test``, ``pause_resume.test``).

What both measure after a ``executor/stop`` or ``executor/pause`` call: the time from the call
to the first zero ``cmd_vel`` received after it (receipt times, monotonic), that no non-zero
command follows it, and the robot at rest on its odometry (``/odom``: the applied velocity of
``robot_sim``) over a window. ``robot_sim``'s 100 Hz odometry is also the witness of a host
stall (this VM sometimes freezes every process for 20 to 200 ms): a call whose zero came late
while the witness shows a gap over ``stall_ms`` is inconclusive and the test repeats it.
"""
import time

from graph_test_util import hold, is_zero_twist, wait_until

PARAMS = [
    ("wait_s", 20.0),              # deadline for the executor to start tracking [s]
    ("warmup_s", 2.0),             # tracking this long before the first call [s]
    ("max_call_to_zero_s", 0.03),  # limit: call -> first zero cmd_vel [s] (2 ticks at 120 Hz + margin)
    ("settle_s", 0.1),             # after the zero, before the at-rest window [s]
    ("rest_window_s", 1.0),        # the odometry must say at rest over this window [s]
    ("rest_v_max_mps", 1e-3),      # |v| of the odometry at rest [m/s]
    ("rest_w_max_radps", 1e-3),    # |w| of the odometry at rest [rad/s]
    ("resume_s", 1.0),             # deadline for a non-zero command after start / resume [s]
    ("stall_ms", 20.0),            # witness gap that makes a call inconclusive [ms]
    ("max_attempts", 3),
]


def params(get):
    """The test's parameters: ``get(name, default)`` (``rospy.get_param('~' + name, default)``)."""
    return {k: float(get(k, d)) for k, d in PARAMS}


def call_to_zero(cmd, t_call, timeout_s):
    """``(t_zero, n_nonzero_after)``: receipt of the first zero cmd_vel after ``t_call``, or None.

    ``n_nonzero_after`` counts the non-zero commands received after that zero so far.
    """
    t_zero = wait_until(lambda: cmd.first(lambda t, m: t > t_call and is_zero_twist(m)), timeout_s, 0.002)
    if t_zero is None:
        return None, 0
    return t_zero, sum(1 for t, m in cmd.snapshot() if t > t_zero and not is_zero_twist(m))


def witness_gap_ms(odom, t_a, t_b):
    """Longest gap [ms] of the odometry witness overlapping ``[t_a, t_b]`` (inf: no samples)."""
    ts = [t for t, _ in odom.snapshot()]
    gaps = [b - a for a, b in zip(ts, ts[1:]) if b >= t_a and a <= t_b]
    return 1e3 * max(gaps) if gaps else float("inf")


def at_rest(odom, t_a, t_b):
    """``(max |v|, max |w|, samples)`` of the odometry received in ``[t_a, t_b]``."""
    tw = [m.twist.twist for t, m in odom.snapshot() if t_a <= t <= t_b]
    return (max((abs(x.linear.x) for x in tw), default=float("inf")),
            max((abs(x.angular.z) for x in tw), default=float("inf")), len(tw))


def check_stopped(case, p, cmd, odom, proxy, what):
    """Call ``proxy`` (a Trigger), then check the zero and the rest; returns ``(gap_s, conclusive)``.

    Asserts: the call succeeds, a zero cmd_vel follows, no non-zero command after it, every
    command zero over the window, and the odometry at rest over ``rest_window_s``.
    """
    t_call = time.monotonic()
    resp = proxy()
    t_answer = time.monotonic()
    case.assertTrue(resp.success, f"{what} refused: {resp.message}")
    t_zero, _ = call_to_zero(cmd, t_call, 2.0)
    case.assertIsNotNone(t_zero, f"no zero cmd_vel within 2 s of the {what} call")
    gap = t_zero - t_call
    t_a = t_zero + p["settle_s"]
    hold(p["settle_s"] + p["rest_window_s"], since=t_zero)
    t_b = t_a + p["rest_window_s"]
    _, nonzero = call_to_zero(cmd, t_call, 0.0)
    v, w, n = at_rest(odom, t_a, t_b)
    n_cmd = sum(1 for t, _ in cmd.snapshot() if t_zero <= t <= t_b)
    stall = witness_gap_ms(odom, t_call, t_zero + 0.005)
    conclusive = gap <= p["max_call_to_zero_s"] or stall <= p["stall_ms"]
    print(f"MEASURED {what}: call to first zero cmd_vel {1e3 * gap:.2f} ms (limit "
          f"{1e3 * p['max_call_to_zero_s']:.1f} ms; answer after {1e3 * (t_answer - t_call):.2f} ms); "
          f"{n_cmd} zero commands and {nonzero} non-zero after it; odometry over {p['rest_window_s']:g} s"
          f" from {1e3 * p['settle_s']:g} ms after: max |v| {v:.2e} m/s, |w| {w:.2e} rad/s ({n} samples); "
          f"witness max gap {stall:.1f} ms ({'ok' if conclusive else 'host stall'}); message: {resp.message}",
          flush=True)
    case.assertEqual(nonzero, 0, f"{nonzero} non-zero cmd_vel after the first zero following the {what} call")
    case.assertGreater(n_cmd, 0.5 * 120 * p["rest_window_s"], f"cmd_vel not published after the {what}")
    case.assertGreater(n, 10, "no odometry over the rest window")
    case.assertLessEqual(v, p["rest_v_max_mps"], f"robot not at rest after the {what}: |v| {v:.3g} m/s")
    case.assertLessEqual(w, p["rest_w_max_radps"], f"robot not at rest after the {what}: |w| {w:.3g} rad/s")
    return gap, conclusive


def wait_moving(case, cmd, since, timeout_s, what):
    """Receipt time of the first non-zero cmd_vel after ``since`` (asserted within ``timeout_s``)."""
    t = wait_until(lambda: cmd.first(lambda t, m: t > since and not is_zero_twist(m)), timeout_s, 0.005)
    case.assertIsNotNone(t, f"no non-zero cmd_vel within {timeout_s:g} s of {what}")
    return t
