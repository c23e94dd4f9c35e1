#!/usr/bin/env python3
"""The waits and checks of the multi-host test (test/multihost/run_multihost.sh), on the probes' CSVs.

No ROS: it reads the files test/multihost/probe.py writes (receipt wall time first). Every wait is
a loop on a deadline; every threshold is an argument. Exit 0 when the check holds, 1 otherwise,
with one line saying what was measured (``MEASURED ...``) and, on a failure, what was expected.

    check_multihost.py converged --status S.csv --e-max-m 0.01 --within-s 30
        the executor runs and its e_norm drops under e_max within within_s of its first `running`
    check_multihost.py cut --odom O.csv --cmd C.csv --status S.csv --t-cut T --t-restore R
                       --cmd-timeout-s 0.5 --slack-s 0.2 --e-max-m 0.01 --resume-within-s 20
                       [--watch-s 5]
        the robot (its own odometry, read on its own host) is exactly still within
        cmd_timeout_s + slack_s of the cut and stays still until the restore; after the restore the
        executor is `running` again, the robot moves and e_norm is back under e_max; every command
        the robot received is finite and within --v-max / --w-max. What follows the restore (the
        commands' gaps, e_norm's peak) is measured over watch_s after it, or until e_norm is back
        under e_max if that is later (the executor may be running and converged at once while a
        TCP backoff still holds its commands back)
    check_multihost.py cut_mocap --pose P.csv --cmd-pc CA.csv --odom O.csv --status S.csv
                       --t-cut T --t-restore R --pose-timeout-s 0.5 --period-s 0.00833 --slack-s 0.2
                       --robot-lag-s 0.1 --e-max-m 0.01 --resume-within-s 20 [--watch-s 5]
        the mocap host cut off (its poses no longer reach the PC, the robot's host still does):
        the executor's cmd_vel (read on the PC) is exactly zero within pose_timeout_s + period_s +
        slack_s of the last pose it received and stays zero until the restore, its status
        stale_pose; the robot's odometry is exactly zero within that + robot_lag_s; after the
        restore the poses return, the executor is `running` again by itself, the robot moves and
        e_norm is back under e_max (e_norm's peak over watch_s after the restore)
"""
import argparse
import math
import sys
import time
from typing import List, Optional, Tuple

POLL_S = 0.1
ODOM_FRESH_S = 0.1  # [s] the odometry (100 Hz) is alive at the cut: a sample this recent
GAP_S = 0.1  # [s] a silence in the commands the robot receives (120 Hz: 8.3 ms apart)


def read_rows(path: str) -> List[List[str]]:
    """The complete lines of a probe CSV (a line still being written is left out)."""
    try:
        with open(path) as f:
            text = f.read()
    except FileNotFoundError:
        return []
    return [line.split(",") for line in text.split("\n")[:-1] if line]


def status_rows(path: str) -> "Status":
    return [(float(r[0]), r[1], float(r[2]), float(r[3])) for r in read_rows(path) if len(r) == 4]


def twist_rows(path: str) -> List[Tuple[float, float, float]]:
    return [(float(r[0]), float(r[1]), float(r[2])) for r in read_rows(path) if len(r) == 3]


Status = List[Tuple[float, str, float, float]]


def first_converged(rows: Status, after: float, e_max: float) -> Optional[float]:
    """Receipt time of the first `running` status after ``after`` with e_norm < e_max."""
    for t, state, e, _tau in rows:
        if t > after and state == "running" and e < e_max:
            return t
    return None


def cmd_converged(a: argparse.Namespace) -> int:
    deadline = time.monotonic() + a.start_within_s + a.within_s
    t_run = None
    while time.monotonic() < deadline:
        rows = status_rows(a.status)
        t_run = next((t for t, s, _e, _tau in rows if s == "running"), None)
        if t_run is not None:
            t_ok = first_converged(rows, t_run, a.e_max_m)
            if t_ok is not None and t_ok - t_run <= a.within_s:
                print(f"MEASURED multihost converged: e_norm < {a.e_max_m} m {t_ok - t_run:.2f} s "
                      f"after the start (limit {a.within_s} s)", flush=True)
                return 0
            if time.monotonic() > deadline - 0.01:
                break
        time.sleep(POLL_S)
    rows = status_rows(a.status)
    what = "never running" if t_run is None else "e_norm not under the threshold"
    print(f"FAILED multihost converged: {what} within {a.within_s} s; "
          f"last status {rows[-1] if rows else 'none'}", flush=True)
    return 1


def pose_rows(path: str) -> List[Tuple[float, float]]:
    return [(float(r[0]), float(r[1])) for r in read_rows(path) if len(r) == 2]


def is_still(v: float, w: float) -> bool:
    return v == 0.0 and w == 0.0


def cmd_cut(a: argparse.Namespace) -> int:
    ok = True
    # -- the stop, on the robot's host
    odom = twist_rows(a.odom)
    during = [(t, v, w) for t, v, w in odom if a.t_cut < t <= a.t_restore]
    moving_before = [r for r in odom if r[0] <= a.t_cut][-20:]
    if not moving_before or a.t_cut - moving_before[-1][0] > ODOM_FRESH_S or len(during) < 2:
        last = f"{a.t_cut - moving_before[-1][0]:.2f} s before the cut" if moving_before else "never"
        print(f"FAILED multihost cut: robot_sim's odometry (read in its own namespace) is not alive: last "
              f"sample {last}, {len(during)} during the cut (robot_sim or the probe dead?)", flush=True)
        return 1
    if not moving_before or all(is_still(v, w) for _t, v, w in moving_before):
        print("FAILED multihost cut: the robot was not moving at the cut", flush=True)
        return 1
    last_moving = max((t for t, v, w in during if not is_still(v, w)), default=None)
    t_still = next((t for t, v, w in during
                    if is_still(v, w) and (last_moving is None or t > last_moving)), None)
    limit = a.cmd_timeout_s + a.slack_s
    if t_still is None:
        print(f"FAILED multihost cut: the robot never stopped during the {a.t_restore - a.t_cut:.2f} s cut "
              f"({len(during)} odometry samples)", flush=True)
        return 1
    latency = t_still - a.t_cut
    cmds = twist_rows(a.cmd)
    last_cmd = max((t for t, _v, _w in cmds if t <= a.t_cut + 0.05), default=float("nan"))
    print(f"MEASURED multihost stop: robot_sim's odometry exactly zero {latency:.3f} s after the cut "
          f"(limit cmd_timeout_s {a.cmd_timeout_s} + slack {a.slack_s} = {limit:.3f} s), "
          f"{t_still - last_cmd:.3f} s after the last cmd_vel it received; still for the rest of the "
          f"{a.t_restore - a.t_cut:.2f} s cut", flush=True)
    if latency > limit:
        print(f"FAILED multihost stop: {latency:.3f} s > {limit:.3f} s", flush=True)
        ok = False
    cmds_during = [t for t, _v, _w in cmds if a.t_cut + 0.05 < t <= a.t_restore]
    if cmds_during:
        print(f"FAILED multihost cut: {len(cmds_during)} cmd_vel reached the robot during the cut (not cut?)",
              flush=True)
        ok = False
    # -- the executor during the cut (its poses come from the mocap host, fed by the robot's odometry)
    status = status_rows(a.status)
    stale = next((t for t, s, _e, _tau in status if a.t_cut < t <= a.t_restore and s == "stale_pose"), None)
    if stale is None:
        print("FAILED multihost cut: the executor never reported stale_pose during the cut", flush=True)
        ok = False
    else:
        print(f"MEASURED multihost executor: stale_pose {stale - a.t_cut:.3f} s after the cut", flush=True)
    # -- the restore: wait (deadline) for running again, robot moving, e_norm back under e_max
    deadline = time.monotonic() + a.resume_within_s
    t_run = t_move = t_ok = None
    while time.monotonic() < deadline:
        status = status_rows(a.status)
        odom = twist_rows(a.odom)
        t_run = next((t for t, s, _e, _tau in status if t > a.t_restore and s == "running"), None)
        t_move = next((t for t, v, w in odom if t > a.t_restore and not is_still(v, w)), None)
        t_ok = first_converged(status, a.t_restore, a.e_max_m)
        if t_run is not None and t_move is not None and t_ok is not None:
            break
        time.sleep(POLL_S)
    # -- then the watch window after the restore (deadline): the statuses must cover it
    t_end = max(t_ok, a.t_restore + a.watch_s) if t_ok is not None else a.t_restore
    deadline = time.monotonic() + a.watch_s + 5.0
    while t_ok is not None and time.monotonic() < deadline and not (status and status[-1][0] >= t_end):
        time.sleep(POLL_S)
        status = status_rows(a.status)
    if t_run is None or t_move is None or t_ok is None:
        print(f"FAILED multihost resume within {a.resume_within_s} s of the restore: running again "
              f"{t_run is not None}, robot moving {t_move is not None}, e_norm < {a.e_max_m} m "
              f"{t_ok is not None}; last status {status[-1] if status else 'none'}", flush=True)
        return 1
    cmd_all = twist_rows(a.cmd)
    v_top = max((abs(v) for _t, v, _w in cmd_all), default=0.0)
    w_top = max((abs(w) for _t, _v, w in cmd_all), default=0.0)
    finite = all(math.isfinite(v) and math.isfinite(w) for _t, v, w in cmd_all)
    print(f"MEASURED multihost commands: {len(cmd_all)} received by the robot, max |v| {v_top:.4f} m/s "
          f"(limit {a.v_max}), max |w| {w_top:.4f} rad/s (limit {a.w_max}), all finite {finite}", flush=True)
    if not finite or v_top > a.v_max or w_top > a.w_max:
        print("FAILED multihost commands: a command above the limits or not finite", flush=True)
        ok = False
    taus = [tau for t, _s, _e, tau in status if a.t_cut < t <= a.t_restore]
    frozen = max(taus) - min(taus) if taus else float("nan")
    cmds_after = [t for t, _v, _w in twist_rows(a.cmd) if a.t_restore < t <= t_end]
    first_cmd = cmds_after[0] if cmds_after else float("nan")
    # gaps in the commands the robot receives after the restore (TCP's retransmission backoff)
    gaps = [(t0, t1) for t0, t1 in zip(cmds_after, cmds_after[1:]) if t1 - t0 > GAP_S]
    steady = gaps[-1][1] if gaps else first_cmd
    e_resume = next(e for t, s, e, _tau in status if t >= t_run and s == "running")
    e_peak = max(e for t, s, e, _tau in status if t_run <= t <= t_end and s == "running")
    r = a.t_restore
    print(f"MEASURED multihost resume: after the restore the robot receives cmd_vel {first_cmd - r:.3f} s, "
          f"the executor is running {t_run - r:.3f} s (e_norm {e_resume:.4f} m, at most {e_peak:.4f} m "
          f"over the {t_end - r:.1f} s after the restore), "
          f"the robot moves {t_move - r:.3f} s, its commands flow without a gap over {GAP_S} s from "
          f"{steady - r:.3f} s (gaps {', '.join(f'{t1 - t0:.2f} s' for t0, t1 in gaps) or 'none'}), "
          f"e_norm < {a.e_max_m} m {t_ok - r:.3f} s; the trajectory "
          f"clock advanced {frozen:.3f} s over the cut's statuses (frozen while stale)", flush=True)
    return 0 if ok else 1


POSE_FRESH_S = 0.25  # [s] the poses (10 Hz mocap) are alive at the cut: one this recent


def first_stop(rows: List[Tuple[float, float, float]], t0: float, t1: float) -> Tuple[Optional[float], int]:
    """The first exactly-zero twist in (t0, t1] after the last non-zero one there, and the rows there."""
    during = [(t, v, w) for t, v, w in rows if t0 < t <= t1]
    last_moving = max((t for t, v, w in during if not is_still(v, w)), default=None)
    t_still = next((t for t, v, w in during
                    if is_still(v, w) and (last_moving is None or t > last_moving)), None)
    return t_still, len(during)


def cmd_cut_mocap(a: argparse.Namespace) -> int:
    ok = True
    poses = pose_rows(a.pose)
    before = [t for t, _st in poses if t <= a.t_cut]
    if not before or a.t_cut - before[-1] > POSE_FRESH_S:
        print(f"FAILED multihost mocap cut: no pose reached the PC in the {POSE_FRESH_S} s before the cut "
              f"(last {a.t_cut - before[-1]:.2f} s before)" if before else
              "FAILED multihost mocap cut: no pose ever reached the PC's probe", flush=True)
        return 1
    status = status_rows(a.status)
    at_cut = [s for t, s, _e, _tau in status if t <= a.t_cut]
    if not at_cut or at_cut[-1] != "running":
        print(f"FAILED multihost mocap cut: the executor is not running at the cut "
              f"(state {at_cut[-1] if at_cut else 'none'}: the trajectory over?)", flush=True)
        return 1
    late = [(t, st) for t, st in poses if a.t_cut + 0.05 < t <= a.t_restore]
    if late:
        print(f"FAILED multihost mocap cut: {len(late)} poses reached the PC during the cut (not cut?)",
              flush=True)
        return 1
    t_last, stamp_last = max((r for r in poses if r[0] <= a.t_restore), key=lambda r: r[0])
    limit = a.pose_timeout_s + a.period_s + a.slack_s
    # -- the executor's zero, on the PC
    cmds = twist_rows(a.cmd_pc)
    t_zero, n_cmd = first_stop(cmds, t_last, a.t_restore)
    if t_zero is None:
        print(f"FAILED multihost mocap cut: the executor's cmd_vel never became zero during the cut "
              f"({n_cmd} commands after the last pose)", flush=True)
        return 1
    zeros_after = sum(1 for t, _v, _w in cmds if t_zero <= t <= a.t_restore)
    print(f"MEASURED multihost mocap stop: the executor's cmd_vel exactly zero {t_zero - t_last:.3f} s after "
          f"the last pose it received ({t_zero - stamp_last:.3f} s after that pose's stamp, "
          f"{t_zero - a.t_cut:.3f} s after the cut; limit pose_timeout_s {a.pose_timeout_s} + period "
          f"{a.period_s:.4f} + slack {a.slack_s} = {limit:.3f} s), then {zeros_after} zero commands "
          f"until the restore", flush=True)
    if t_zero - t_last > limit:
        print(f"FAILED multihost mocap stop: {t_zero - t_last:.3f} s > {limit:.3f} s", flush=True)
        ok = False
    stale = next((t for t, s, _e, _tau in status if a.t_cut < t <= a.t_restore and s == "stale_pose"), None)
    if stale is None:
        print("FAILED multihost mocap cut: the executor never reported stale_pose during the cut", flush=True)
        ok = False
    # -- the robot, on its own host
    odom = twist_rows(a.odom)
    t_still, n_odom = first_stop(odom, t_last, a.t_restore)
    r_limit = limit + a.robot_lag_s
    if t_still is None:
        print(f"FAILED multihost mocap cut: the robot never stopped during the cut "
              f"({n_odom} odometry samples)", flush=True)
        return 1
    print(f"MEASURED multihost mocap robot: robot_sim's odometry exactly zero {t_still - t_last:.3f} s after "
          f"the executor's last pose ({t_still - t_zero:.3f} s after its first zero; limit {r_limit:.3f} s), "
          f"still until the restore", flush=True)
    if t_still - t_last > r_limit:
        print(f"FAILED multihost mocap robot: {t_still - t_last:.3f} s > {r_limit:.3f} s", flush=True)
        ok = False
    # -- the restore: poses, running, commands, the robot moving, e_norm under e_max (deadline)
    deadline = time.monotonic() + a.resume_within_s
    t_pose = t_run = t_cmd = t_move = t_ok = None
    while time.monotonic() < deadline:
        status, odom, cmds = status_rows(a.status), twist_rows(a.odom), twist_rows(a.cmd_pc)
        t_pose = next((t for t, _st in pose_rows(a.pose) if t > a.t_restore), None)
        t_run = next((t for t, s, _e, _tau in status if t > a.t_restore and s == "running"), None)
        t_cmd = next((t for t, v, w in cmds if t > a.t_restore and not is_still(v, w)), None)
        t_move = next((t for t, v, w in odom if t > a.t_restore and not is_still(v, w)), None)
        t_ok = first_converged(status, a.t_restore, a.e_max_m)
        if None not in (t_pose, t_run, t_cmd, t_move, t_ok):
            break
        time.sleep(POLL_S)
    if None in (t_pose, t_run, t_cmd, t_move, t_ok):
        print(f"FAILED multihost mocap resume within {a.resume_within_s} s of the restore: a pose "
              f"{t_pose is not None}, running again {t_run is not None}, a non-zero command "
              f"{t_cmd is not None}, robot moving {t_move is not None}, e_norm < {a.e_max_m} m "
              f"{t_ok is not None}; last status {status[-1] if status else 'none'}", flush=True)
        return 1
    assert t_pose is not None and t_run is not None and t_cmd is not None and t_move is not None
    assert t_ok is not None
    t_end = max(t_ok, a.t_restore + a.watch_s)
    deadline = time.monotonic() + a.watch_s + 5.0
    while time.monotonic() < deadline and not (status and status[-1][0] >= t_end):
        time.sleep(POLL_S)
        status = status_rows(a.status)
    cmds = twist_rows(a.cmd_pc)
    v_top = max((abs(v) for _t, v, _w in cmds), default=0.0)
    w_top = max((abs(w) for _t, _v, w in cmds), default=0.0)
    finite = all(math.isfinite(v) and math.isfinite(w) for _t, v, w in cmds)
    if not finite or v_top > a.v_max or w_top > a.w_max:
        print(f"FAILED multihost mocap commands: max |v| {v_top:.4f} m/s, max |w| {w_top:.4f} rad/s, "
              f"all finite {finite} (limits {a.v_max}, {a.w_max})", flush=True)
        ok = False
    taus = [tau for t, s, _e, tau in status
            if stale is not None and stale <= t <= a.t_restore and s == "stale_pose"]
    held = max(taus) - min(taus) if taus else float("nan")
    e_peak = max((e for t, s, e, _tau in status if t_run <= t <= t_end and s == "running"),
                 default=float("nan"))
    r = a.t_restore
    print(f"MEASURED multihost mocap resume (by itself, no service call): after the restore the first pose "
          f"reaches the PC {t_pose - r:.3f} s, the executor is running {t_run - r:.3f} s, its first non-zero "
          f"command {t_cmd - r:.3f} s, the robot moves {t_move - r:.3f} s, e_norm < {a.e_max_m} m "
          f"{t_ok - r:.3f} s (at most {e_peak:.4f} m over the {t_end - r:.1f} s after the restore); the "
          f"trajectory clock advanced {held:.3f} s over the stale statuses of the cut; every command within "
          f"the limits (max |v| {v_top:.4f} m/s, |w| {w_top:.4f} rad/s)", flush=True)
    return 0 if ok else 1


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("converged")
    c.set_defaults(func=cmd_converged)
    c.add_argument("--status", required=True)
    c.add_argument("--e-max-m", type=float, required=True)
    c.add_argument("--within-s", type=float, required=True)
    c.add_argument("--start-within-s", type=float, default=30.0)
    k = sub.add_parser("cut")
    k.set_defaults(func=cmd_cut)
    for name in ("--odom", "--cmd", "--status"):
        k.add_argument(name, required=True)
    for name in ("--t-cut", "--t-restore", "--cmd-timeout-s", "--slack-s", "--e-max-m", "--resume-within-s"):
        k.add_argument(name, type=float, required=True)
    k.add_argument("--watch-s", type=float, default=5.0,
                   help="[s] after the restore, the window of the commands' gaps and e_norm's peak")
    k.add_argument("--v-max", type=float, default=0.22, help="[m/s] the robot's |v| limit")
    k.add_argument("--w-max", type=float, default=2.84, help="[rad/s] the robot's |w| limit")
    c = sub.add_parser("cut_mocap")
    c.set_defaults(func=cmd_cut_mocap)
    for name in ("--pose", "--cmd-pc", "--odom", "--status"):
        c.add_argument(name, required=True)
    for name in ("--t-cut", "--t-restore", "--pose-timeout-s", "--period-s", "--slack-s", "--e-max-m",
                 "--resume-within-s"):
        c.add_argument(name, type=float, required=True)
    c.add_argument("--robot-lag-s", type=float, default=0.1,
                   help="[s] the robot's odometry zero this long after the executor's limit at most")
    c.add_argument("--watch-s", type=float, default=5.0,
                   help="[s] after the restore, the window of e_norm's peak")
    c.add_argument("--v-max", type=float, default=0.22, help="[m/s] the robot's |v| limit")
    c.add_argument("--w-max", type=float, default=2.84, help="[rad/s] the robot's |w| limit")
    a = ap.parse_args(argv)
    return a.func(a)  # (not a.cmd: the cut's --cmd has that name)


if __name__ == "__main__":
    sys.exit(main())
