"""The multi-host test's checker (test/multihost/check_multihost.py) on synthetic probe files.

It must pass a robot that stops within cmd_timeout_s + slack of the cut and resumes after the
restore, and fail one that keeps moving, stops late, has dead odometry, never resumes, or
receives a command above the limits or NaN; the convergence wait must pass a run under the
threshold and fail one above it. The mocap host's cut must pass an executor whose cmd_vel is zero
within pose_timeout_s + one period + slack of its last pose, the robot stopping with it, and that
resumes; and fail one zeroing late or never, a robot stopping late, poses still arriving, no
resume, or a run already over at the cut. No ROS.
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


def write_probes(tmp_path, rows):
    """Each probe's rows as TMP/NAME.csv: ``{name: path}``."""
    paths = {}
    for name, lines in rows.items():
        p = tmp_path / f"{name}.csv"
        p.write_text("\n".join(lines) + "\n")
        paths[name] = str(p)
    return paths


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
    return write_probes(tmp_path, {"odom": odom, "cmd": cmd, "status": status})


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


# -- the mocap host's cut: the executor's pose watchdog, seen on the PC and on the robot
POSE_TIMEOUT_S = 0.5
PERIOD_S = 1 / 120
T_LAST_POSE = T_CUT - 0.05  # the last pose reaching the PC (10 Hz, at 990.05 + k / 10) before the cut


def write_mocap_run(tmp_path, zero_after_s=0.505, robot_after_s=0.01, resume_s=1.4, poses_in_cut=False,
                    resumes=True, state_at_cut="running"):
    """Probe files of a mocap cut: poses 10 Hz, cmd 120 Hz on the PC, odom 100 Hz, status 10 Hz."""
    t_zero = T_LAST_POSE + zero_after_s
    t_back = T_RESTORE + resume_s if resumes else 1e9
    rows = {"pose": [], "cmd_pc": [], "odom": [], "status": []}
    for t in (990.05 + k / 10 for k in range(200)):
        if t <= T_LAST_POSE + 1e-9 or t >= t_back or (poses_in_cut and t < T_RESTORE):
            rows["pose"].append(f"{t:.3f},{t - 0.002:.3f}")
    for name, hz in (("cmd_pc", 120), ("odom", 100)):
        stop = t_zero + (robot_after_s if name == "odom" else 0.0)
        for t in (990.0 + k / hz for k in range(20 * hz)):
            still = stop < t < t_back + (0.01 if name == "odom" else 0.0)
            rows[name].append(f"{t:.4f},{0.0 if still else 0.07},{0.0 if still else 0.14}")
    for t in (990.02 + k / 10 for k in range(200)):
        stale = T_LAST_POSE + POSE_TIMEOUT_S < t < t_back
        state = "stale_pose" if stale else (state_at_cut if T_CUT - 2.0 < t <= T_CUT else "running")
        rows["status"].append(f"{t:.3f},{state},{'nan' if stale else '0.002'},{min(t, t_zero) - 990.0:.3f}")
    return write_probes(tmp_path, rows)


def run_cut_mocap(paths, resume_within_s=0.5):
    return check_multihost.main([
        "cut_mocap", "--pose", paths["pose"], "--cmd-pc", paths["cmd_pc"], "--odom", paths["odom"],
        "--status", paths["status"], "--t-cut", str(T_CUT), "--t-restore", str(T_RESTORE),
        "--pose-timeout-s", str(POSE_TIMEOUT_S), "--period-s", str(PERIOD_S), "--slack-s", str(SLACK_S),
        "--robot-lag-s", "0.1", "--e-max-m", str(E_MAX_M), "--resume-within-s", str(resume_within_s),
        "--watch-s", "2"])


def test_a_mocap_cut_stopping_in_time_and_resuming_passes(tmp_path, capsys):
    assert run_cut_mocap(write_mocap_run(tmp_path)) == 0
    out = capsys.readouterr().out
    assert "MEASURED multihost mocap stop" in out and "MEASURED multihost mocap resume" in out


@pytest.mark.parametrize("kwargs", [
    {"zero_after_s": POSE_TIMEOUT_S + PERIOD_S + SLACK_S + 0.05},  # the executor's zero late
    {"zero_after_s": 10.0},                                        # never zero during the cut
    {"robot_after_s": 0.4},                                        # the robot stops late
    {"poses_in_cut": True},                                        # the poses were not cut
    {"resumes": False},                                            # never running again
    {"state_at_cut": "finished"},                                  # the run over before the cut
])
def test_a_bad_mocap_cut_fails(tmp_path, kwargs):
    assert run_cut_mocap(write_mocap_run(tmp_path, **kwargs)) == 1
