"""The executor's health levels (trajectory_tracking.health): OK / WARN / ERROR as documented."""

import pytest

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.health import (
    CHECKS,
    ERROR,
    OK,
    TRACKING_STATES,
    WARN,
    CounterRate,
    HealthInputs,
    HealthThresholds,
    as_dict,
    command_rate_check,
    evaluate,
    limits_check,
    pose_age_check,
    pose_rate_check,
    watchdog_check,
    worst,
)

TH = HealthThresholds()


def _inp(**kw):
    base = dict(now_s=100.0, controller="robust", state="running", pose_stamp_s=99.95, pose_rate_hz=10.0,
                cmd_rate_hz=120.0, rate_hz=120.0)
    base.update(kw)
    return HealthInputs(**base)


def test_a_healthy_tracking_run_is_ok_in_every_check():
    checks = evaluate(_inp(), TH)
    assert [c.name for c in checks] == list(CHECKS)
    assert worst(checks) == OK, [(c.name, c.message) for c in checks]


@pytest.mark.parametrize("age, level", [(0.0, OK), (0.25, OK), (0.2501, WARN), (0.5, WARN), (0.5001, ERROR),
                                        (30.0, ERROR)])
def test_pose_age_levels_at_the_thresholds(age, level):
    assert pose_age_check(_inp(pose_stamp_s=100.0 - age), TH).level == level


def test_pose_age_level_never_decreases_as_the_pose_ages():
    levels = [pose_age_check(_inp(pose_stamp_s=100.0 - 0.01 * i), TH).level for i in range(200)]
    assert levels == sorted(levels) and levels[0] == OK and levels[-1] == ERROR


@pytest.mark.parametrize("state", ["waiting", "ready", "paused", "finished", "stopped", "suspended", "error"])
def test_a_pose_problem_is_at_most_a_warning_when_not_tracking(state):
    assert state not in TRACKING_STATES
    assert pose_age_check(_inp(state=state, pose_stamp_s=None), TH).level == WARN
    assert pose_age_check(_inp(state=state, pose_stamp_s=0.0), TH).level == WARN
    assert pose_rate_check(_inp(state=state, pose_rate_hz=0.0), TH).level == WARN
    assert pose_age_check(_inp(state=state), TH).level == OK


def test_the_stale_pose_state_counts_as_tracking():
    assert pose_age_check(_inp(state="stale_pose", pose_stamp_s=99.0), TH).level == ERROR


@pytest.mark.parametrize("controller", ["intermittent", "open_loop"])
def test_pose_checks_do_not_apply_without_a_pose_stream(controller):
    inp = _inp(controller=controller, streamed=False, pose_stamp_s=10.0, pose_rate_hz=0.0)
    assert pose_age_check(inp, TH).level == OK
    assert pose_rate_check(inp, TH).level == OK


@pytest.mark.parametrize("rate, level", [(10.0, OK), (8.0, OK), (7.9, WARN), (4.0, WARN), (3.9, ERROR),
                                         (0.0, ERROR), (None, WARN)])
def test_pose_rate_levels_at_the_thresholds(rate, level):
    assert pose_rate_check(_inp(pose_rate_hz=rate), TH).level == level


@pytest.mark.parametrize("rate, level", [(120.0, OK), (114.0, OK), (113.9, WARN), (96.0, WARN), (95.9, ERROR),
                                         (0.0, ERROR), (126.0, OK), (126.1, WARN), (None, WARN)])
def test_command_rate_levels_against_the_nominal_rate(rate, level):
    assert command_rate_check(_inp(cmd_rate_hz=rate), TH).level == level


def test_a_command_above_the_limits_is_an_error_unless_allowed_on_purpose():
    assert limits_check(_inp(limit_violations=0, saturated=40)).level == OK
    assert limits_check(_inp(limit_violations=1)).level == ERROR
    assert limits_check(_inp(limit_violations=1, allow_limits_above_robot=True)).level == WARN


def test_watchdog_levels():
    assert watchdog_check(_inp()).level == OK
    assert watchdog_check(_inp(state="stale_pose")).level == ERROR
    assert watchdog_check(_inp(state="error", reason="bad k")).level == ERROR
    assert "bad k" in watchdog_check(_inp(state="error", reason="bad k")).message
    assert watchdog_check(_inp(liveness={"heartbeat": "dead", "odom": "off"})).level == ERROR
    assert watchdog_check(_inp(liveness={"heartbeat": "alive", "odom": "off"})).level == OK
    assert watchdog_check(_inp(state="stopped")).level == OK


def test_every_check_reports_its_values_and_thresholds():
    checks = as_dict(evaluate(_inp(), TH))
    assert dict(checks["pose age"].values)["warn_above_s"] == "0.25"
    assert dict(checks["pose rate"].values)["error_below_hz"] == "4"
    assert dict(checks["command rate"].values)["nominal_hz"] == "120"
    assert all(c.message for c in checks.values())


def test_counter_rate_measures_a_steady_counter_over_its_window():
    r = CounterRate(2.0)
    assert r.rate() is None
    for i in range(50):  # 10 counts per second, sampled at 1 Hz
        r.add(float(i), 10 * i)
        if i >= 1:
            assert r.rate() == pytest.approx(10.0)
    for i in range(50, 53):  # the counter stops: within the window the rate falls to 0
        r.add(float(i), 490)
    assert r.rate() == pytest.approx(0.0)


def test_counter_rate_restarts_when_time_or_the_count_goes_back():
    r = CounterRate(2.0)
    r.add(10.0, 100)
    r.add(11.0, 110)
    r.add(5.0, 0)  # time went back: a fresh window
    assert r.rate() is None
    r.add(6.0, 10)
    assert r.rate() == pytest.approx(10.0)
    r.add(7.0, 3)  # count went back (a node restart): fresh
    assert r.rate() is None


@pytest.mark.parametrize("kw", [dict(pose_age_warn_s=0.0), dict(pose_age_error_s=0.1),
                                dict(pose_rate_error_hz=9.0), dict(cmd_rate_warn_ratio=1.5),
                                dict(cmd_rate_error_ratio=0.99), dict(rate_window_s=float("nan")),
                                dict(pose_rate_warn_hz=-1.0)])
def test_inconsistent_thresholds_are_refused_naming_the_parameter(kw):
    with pytest.raises(ParameterError, match="~diag_"):
        HealthThresholds(**kw)
