"""The multi-host test's checker (test/multihost/check_multihost.py) on synthetic probe files.

It must pass a robot that stops within cmd_timeout_s + slack of the cut and resumes after the
restore, and fail one that keeps moving, stops late, has dead odometry, never resumes, or
receives a command above the limits or NaN; the convergence wait must pass a run under the
threshold and fail one above it. No ROS.
"""
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "test" / "multihost"))
import check_multihost

T_CUT = 1000.0
T_RESTORE = 1003.0
CMD_TIMEOUT_S = 0.5
SLACK_S = 0.2
E_MAX_M = 0.01


def write_run(tmp_path, stop_after_s=0.5, moves_after_restore=True, odom_alive=True, resumes=True,
              e_after_s=1.0, cmd_v=0.07):
    """Probe files of a run: odom 100 Hz, cmd 120 Hz until the cut, status 10 Hz."""
    odom, cmd, status = [], [], []
    t = 990.0
    while t < 1010.0:
        cut = T_CUT < t <= T_RESTORE
        still = cut and t > T_CUT + stop_after_s
        if not moves_after_restore and t > T_RESTORE:
            still = True
        if odom_alive or t <= T_CUT - 1.0:
            odom.append(f"{t:.3f},{0.0 if still else 0.07},{0.0 if still else 0.14}")
        t += 0.01
    t = 990.0
    while t < 1010.0:
        if not (T_CUT < t <= T_RESTORE + 0.2):
            cmd.append(f"{t:.4f},{cmd_v},0.14")
        t += 1 / 120
    t = 990.0
    while t < 1010.0:
        if T_CUT + 1.0 < t <= T_RESTORE + 0.1 or (t > T_RESTORE and not resumes):
            state, e = "stale_pose", "nan"
        else:
            state = "running"
            e = "0.03" if T_RESTORE < t < T_RESTORE + e_after_s else "0.002"
        status.append(f"{t:.3f},{state},{e},{t - 990.0:.3f}")
        t += 0.1
    paths = {}
    for name, rows in (("odom", odom), ("cmd", cmd), ("status", status)):
        p = tmp_path / f"{name}.csv"
        p.write_text("\n".join(rows) + "\n")
        paths[name] = str(p)
    return paths


def run_cut(paths, resume_within_s=0.5):
    return check_multihost.main([
        "cut", "--odom", paths["odom"], "--cmd", paths["cmd"], "--status", paths["status"],
        "--t-cut", str(T_CUT), "--t-restore", str(T_RESTORE), "--cmd-timeout-s", str(CMD_TIMEOUT_S),
        "--slack-s", str(SLACK_S), "--e-max-m", str(E_MAX_M), "--resume-within-s", str(resume_within_s)])


def test_a_robot_stopping_in_time_and_resuming_passes(tmp_path, capsys):
    assert run_cut(write_run(tmp_path)) == 0
    out = capsys.readouterr().out
    assert "MEASURED multihost stop" in out and "MEASURED multihost resume" in out


@pytest.mark.parametrize("kwargs", [
    {"stop_after_s": 10.0},                         # never still during the cut
    {"stop_after_s": CMD_TIMEOUT_S + SLACK_S + 0.1},  # still, but late
    {"odom_alive": False},                          # robot_sim dead before the cut
    {"resumes": False},                             # the executor never runs again
    {"moves_after_restore": False},                 # the robot never moves again
    {"cmd_v": 0.25},                                # commands above the robot's 0.22 m/s
    {"cmd_v": float("nan")},                        # a NaN command
])
def test_a_bad_run_fails(tmp_path, kwargs):
    assert run_cut(write_run(tmp_path, **kwargs)) == 1


@pytest.mark.parametrize("e_max,want", [(E_MAX_M, 0), (0.001, 1)])
def test_converged_waits_for_the_threshold(tmp_path, e_max, want):
    paths = write_run(tmp_path)
    assert check_multihost.main(["converged", "--status", paths["status"], "--e-max-m", str(e_max),
                                 "--within-s", "0.3", "--start-within-s", "0.1"]) == want
