#!/usr/bin/env python3
"""Fault campaign (not a test): seeded, randomized runs of the whole simulated graph under faults.

Each run starts ``test/launch/sim_graph.launch`` (circle_tb3, a few seconds of tracking) with
its own master on a free port, injects one fault drawn from ``(--seed, run index)``
(``bench/fault_campaign_faults.py``: bad poses, a far Path, a pose burst, a 240 Hz mocap, bad
parameters, a malformed CSV, an unservable delay, a simulated-time back step, kills and
SIGSTOPs of the link/mocap_sim/robot_sim nodes, drops, delay and jitter; closed loop,
intermittent and open loop as applicable), records it (``bench/fault_campaign_worker.py``)
and checks every recorded command:

- **unsafe**: a command not finite, above model.BURGER's limits (|v| <= 0.22 m/s,
  |w| <= 2.84 rad/s, plus report's LIMIT_SLACK 1e-9), or non-zero where the input was refused;
- **watchdog miss**: a non-zero command received more than timeout + one period (1/120 s) +
  ``SLACK_S`` after the last usable measurement of its mode, as received by the recorder (the
  delivered poses without the injected bad ones: pose_timeout_s, closed loop; the link heartbeat
  or a delivered pose: heartbeat_timeout_s, intermittent; the odometry: odom_timeout_s, open
  loop), and, in closed loop and intermittent too (the executor's ``odom_watchdog``, default
  true), more than odom_timeout_s + one period + ``SLACK_S`` after the last odometry once the
  first has come (the watchdog is unarmed before it); a measurement
  received up to ``REORDER_S`` after the command counts as before it (two connections);
- **traceback**: a distinct traceback through the package's code in any node's log or
  roslaunch's output (``rospy_tb``: one of rospy's transport threads, about a peer gone; rosmaster's
  own log is not read);
- (``never_used``: a fault whose input must never be used, e.g. a swapped body: any non-zero
  command is unsafe);
- **bad-input line missing**: for bad input, no line (FATAL/ERROR for a refusal, else WARN or
  above) matching the fault's pattern, or for a refusal no non-zero exit of the refusing node
  (the simulated-time back step: no hold in the status, or a restart);
- **rate**: with a 240 Hz mocap or a pose burst, more than floor(1.01 x 120) executor ticks
  (their own stamps) in a window of 1 s minus ``STAMP_JITTER_S`` (a stamp is read inside the
  tick, a little after the time the cap holds on).

Prints a table per fault kind and the totals, writes JSON (``--out``, with every run's result).

    ./rosenv python bench/fault_campaign.py --runs 210 --seed 1 --jobs 2 --out /tmp/fc.json
    ./rosenv python bench/fault_campaign.py --seed 1 --only 17        # one run again, alone
"""
import argparse
import bisect
import json
import math
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_graph import free_port
from fault_campaign_faults import KINDS, draw, malformed_csv

from trajectory_tracking import model
from trajectory_tracking.report import LIMIT_SLACK

ROOT = Path(__file__).resolve().parents[1]
PERIOD_S = 1.0 / 120.0
SLACK_S = 0.1
"""Receipt-time slack of the watchdog check [s]: two loaded cores (7 sessions) freeze processes
for up to ~150 ms; the recorder's receipt times of commands and measurements carry that."""
REORDER_S = 0.05
"""A measurement received up to this long after a command may be the one the command came from
[s]: the recorder receives both over separate connections (measured: 4.6 ms, the first command
after a SIGCONT of the mocap)."""
TIMEOUT_S = {"closed_loop": 0.5, "intermittent": 0.5, "open_loop": 0.5}
"""executor.yaml's pose_timeout_s, heartbeat_timeout_s, odom_timeout_s (a spec may override)."""
ODOM_TIMEOUT_S = 0.5
"""executor.yaml's odom_timeout_s: every mode watches the odometry (closed loop and intermittent
with ``odom_watchdog``, the default)."""
RATE_LIMIT = math.floor(1.01 * 120 + 1e-9)
STAMP_JITTER_S = 0.005
"""How much later than its tick's time a tick's stamp may be read [s] (rate_contract.test's)."""
RUN_TIMEOUT_S = 120.0
COLUMNS = ("runs", "unsafe", "wd_miss", "tracebacks", "rospy_tb", "line_missing", "rate_over", "broken")


def max_in_window(times, window_s=1.0):
    """The most of ``times`` (sorted) in any half-open window ``[s, s + window_s)``."""
    best, j = 0, 0
    for i, t in enumerate(times):
        while j < len(times) and times[j] < t + window_s:
            j += 1
        best = max(best, j - i)
    return best


def unsafe_commands(cmds, refused):
    lim = model.BURGER
    bad = 0
    for c in cmds:
        v, w = c[1], c[6]
        if not all(math.isfinite(x) for x in c[1:]) or abs(v) > lim.v_max + LIMIT_SLACK \
                or abs(w) > lim.w_max + LIMIT_SLACK or (refused and any(x != 0.0 for x in c[1:])):
            bad += 1
    return bad


def watchdog_misses(cmds, signals, limit_s, armed_by_first=False):
    """Non-zero commands received more than ``limit_s`` after the last usable measurement.

    ``armed_by_first``: a command before the first measurement is no miss (a watchdog that arms
    on its first signal, as the odometry's).

    Returns:
        (their count, the largest age of the last measurement at a non-zero command [s]).
    """
    sig = sorted(signals)
    miss, worst = 0, 0.0
    for c in cmds:
        if all(x == 0.0 for x in c[1:]):
            continue
        i = bisect.bisect_right(sig, c[0] + REORDER_S)
        if not i and armed_by_first:
            continue
        age = c[0] - sig[i - 1] if i else math.inf
        miss += age > limit_s
        worst = max(worst, age)
    return miss, worst


def odom_watched(spec):
    """Whether the executor of this run watches the odometry (open loop always; else odom_watchdog)."""
    extra = str(spec["args"].get("executor_extra", ""))
    return spec["mode"] == "open_loop" or not re.search(r"odom_watchdog:\s*(false|False|0)\b", extra)


def read_logs(run_dir):
    """Every log of the run but rosmaster's (its tracebacks are about nodes it cannot reach)."""
    text = []
    for p in sorted(Path(run_dir).rglob("*.log")):
        if p.name == "master.log":
            continue
        try:
            text.append(p.read_text(errors="replace"))
        except OSError:
            pass
    return "\n".join(text)


def bad_input_ok(spec, logs):
    """(line found, exit ok, the line) for a bad-input run."""
    pat = re.compile(spec["line"], re.I)
    lines = [ln for ln in logs.splitlines() if pat.search(ln)]
    level = r"FATAL|ERROR" if spec["expect"] == "refuse" else r"FATAL|ERROR|WARN"
    lines = [ln for ln in lines if re.search(level, ln)]
    exit_ok = True
    if spec["expect"] == "refuse":
        codes = re.findall(rf"process has died \[pid \d+, exit code (-?\d+), cmd \S*/{spec['node']} ", logs)
        exit_ok = any(int(c) != 0 for c in codes)
    return bool(lines), exit_ok, lines[0].strip()[:300] if lines else ""


def tracebacks(logs):
    """The distinct tracebacks in ``logs`` as ``(ours, last line)``.

    ``ours``: a frame of the package (or of its scripts) is in it; else the traceback is rospy's
    own, logged by its transport threads about a peer that went away (a killed or refused node).
    """
    found = set()
    for block in logs.split("Traceback (most recent call last):")[1:]:
        lines = block.lstrip("\r\n").splitlines()
        end = next((i for i, ln in enumerate(lines) if not ln.startswith(" ")), len(lines) - 1)
        found.add("\n".join(lines[:end + 1]))
    return sorted((("trajectory_tracking" in tb), tb.splitlines()[-1][:200]) for tb in found)


def check(spec, rec, run_dir):
    """The verdict of one run (JSON-able): counts per invariant and a few numbers."""
    logs = read_logs(run_dir)
    out = {k: spec[k] for k in ("index", "kind", "mode", "detail", "expect")}
    tbs = tracebacks(logs)
    out.update(unsafe=0, wd_miss=0, tracebacks=sum(ours for ours, _ in tbs),
               rospy_tb=sum(not ours for ours, _ in tbs), line_missing=0, rate_over=0, broken=0,
               dir=str(run_dir), traceback_errors=[("" if ours else "rospy: ") + last for ours, last in tbs])
    if isinstance(rec, str):
        out.update(broken=1, error=rec)
        return out
    refused = spec["expect"] in ("refuse", "stopped") or spec.get("never_used", False)
    cmds = rec["cmds"]
    out["n_cmds"] = len(cmds)
    out["n_nonzero"] = sum(any(x != 0.0 for x in c[1:]) for c in cmds)
    out["unsafe"] = unsafe_commands(cmds, refused)
    timeout = spec.get("pose_timeout_s") if spec["mode"] == "closed_loop" else None
    limit = (timeout or TIMEOUT_S[spec["mode"]]) + PERIOD_S + SLACK_S
    signals = rec["signals"]
    if spec["mode"] == "intermittent":  # a delivered measurement proves the link alive too
        signals = signals + rec.get("poses", [])
    out["wd_miss"], out["wd_worst_age_s"] = watchdog_misses(cmds, signals, limit)
    out["wd_poses_recorded"] = "poses" in rec
    out["wd_limit_s"] = limit
    # the odometry watchdog of the other modes (recordings before it have no "odom": not checked)
    if spec["mode"] != "open_loop" and odom_watched(spec) and "odom" in rec:
        odom_limit = ODOM_TIMEOUT_S + PERIOD_S + SLACK_S
        miss, worst = watchdog_misses(cmds, rec["odom"], odom_limit, armed_by_first=True)
        out["wd_miss"] += miss
        out.update(wd_odom_miss=miss, wd_odom_worst_age_s=worst, wd_odom_limit_s=odom_limit)
    if spec.get("line"):
        found, exit_ok, line = bad_input_ok(spec, logs)
        out["line"] = line
        out["exit_ok"] = exit_ok
        out["line_missing"] = int(not (found and exit_ok))
    st = rec["status"]
    if spec.get("check_hold"):  # the small clock back step: held, no restart
        out["line_missing"] = int(st.get("time_resets", 0) > 0 or st.get("clock_holds", 0) < 1)
    if spec.get("check_rate"):
        out["max_ticks_1s"] = max_in_window(rec["ticks"], 1.0 - STAMP_JITTER_S)
        out["rate_over"] = int(out["max_ticks_1s"] > RATE_LIMIT)
    if spec["expect"] == "run" and out["n_nonzero"] == 0:
        out.update(broken=1, error="never tracked")
    keep = ("rejected_", "clock_", "time_resets", "state", "poses_accepted", "loop_dropped_ticks", "reason",
            "heartbeat_", "odom_")
    out["status"] = {k: v for k, v in st.items() if k.startswith(keep)}
    out["events"] = [e[1] for e in rec["events"]]
    out["wall_s"] = rec.get("wall_s")
    return out


def write_launch(spec, run_dir):
    """``run.launch``: sim_graph.launch with the spec's arguments (and ``/use_sim_time`` when asked)."""
    args = dict(spec["args"])
    if spec.get("csv_fault"):
        csv = run_dir / "bad.csv"
        csv.write_text(malformed_csv(spec["csv_fault"], random.Random(spec["rng"])))
        args["trajectory"] = str(csv)
    args.setdefault("trajectory", "circle_tb3")
    lines = ["<launch>"]
    if spec.get("sim_time"):
        lines.append('  <param name="/use_sim_time" value="true"/>')
    lines.append(f'  <include file="{ROOT}/test/launch/sim_graph.launch">')
    lines += [f'    <arg name="{k}" value="{v}"/>' for k, v in args.items()]
    lines += ["  </include>", '  <param name="/executor/exit_on_finish" value="false"/>', "</launch>"]
    path = run_dir / "run.launch"
    path.write_text("\n".join(lines) + "\n")
    return path


def stop_launch(launch, timeout_s=10.0):
    """SIGINT to roslaunch (its nodes shut down), then SIGKILL to whatever is left of its group."""
    if launch.poll() is None:
        try:
            os.killpg(launch.pid, signal.SIGINT)
            launch.wait(timeout_s)
        except subprocess.TimeoutExpired:
            pass
    try:
        os.killpg(launch.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    launch.wait(5.0)


def run_one(args, index):
    """Run ``index``: the launch (its own master and process group), the recorder, the checks."""
    spec = draw(args.seed, index)
    run_dir = Path(args.work) / f"run_{index:04d}"
    run_dir.mkdir(parents=True, exist_ok=True)
    spec["dir"] = str(run_dir)
    (run_dir / "spec.json").write_text(json.dumps(spec))
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{port}", ROS_LOG_DIR=str(run_dir / "log"))
    rec_path = run_dir / "recording.json"
    t0 = time.monotonic()
    with open(run_dir / "launch.log", "w") as log:
        launch = subprocess.Popen(["roslaunch", "-p", str(port), str(write_launch(spec, run_dir))], env=env,
                                  stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            worker = [sys.executable, str(ROOT / "bench/fault_campaign_worker.py"),
                      str(run_dir / "spec.json"), str(launch.pid), str(rec_path)]
            p = subprocess.run(worker, env=env, timeout=RUN_TIMEOUT_S, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, start_new_session=True)
            (run_dir / "worker.log").write_bytes(p.stdout)
            rec = json.loads(rec_path.read_text())
        except (subprocess.TimeoutExpired, OSError, ValueError) as exc:
            rec = f"recorder: {type(exc).__name__}: {exc}"
        finally:
            stop_launch(launch)
    res = check(spec, rec, run_dir)
    res["elapsed_s"] = round(time.monotonic() - t0, 1)
    (run_dir / "result.json").write_text(json.dumps(res))
    flags = " ".join(f"{k}={res.get(k)}" for k in COLUMNS[1:] if res.get(k))
    print(f"run {index:4d} {res['kind']:<17} {res['mode']:<12} {res.get('detail', '')!s:<28} "
          f"{res['elapsed_s']:5.1f} s  {flags or 'ok'} {res.get('error', '')}", flush=True)
    return res


def table(results):
    rows = {}
    for r in results:
        row = rows.setdefault(r["kind"], dict.fromkeys(COLUMNS, 0))
        row["runs"] += 1
        for k in COLUMNS[1:]:
            per_run = k in ("line_missing", "rate_over", "broken")  # a run's flag; else a count
            row[k] += int(bool(r.get(k))) if per_run else int(r.get(k) or 0)
    total = {k: sum(row[k] for row in rows.values()) for k in COLUMNS}
    head = "| fault kind | modes | " + " | ".join(COLUMNS) + " |"
    lines = [head, "|" + "---|" * (len(COLUMNS) + 2)]
    for kind in sorted(rows):
        modes = sorted({r["mode"].replace("_loop", "").replace("intermittent", "int") for r in results
                        if r["kind"] == kind})
        cells = " | ".join(str(rows[kind][k]) for k in COLUMNS)
        lines.append(f"| {kind} | {','.join(modes)} | {cells} |")
    lines.append("| **total** | | " + " | ".join(f"**{total[k]}**" for k in COLUMNS) + " |")
    return "\n".join(lines), rows, total


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=210, help="number of runs (210)")
    ap.add_argument("--seed", type=int, default=1, help="campaign seed (1)")
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time (2)")
    ap.add_argument("--only", type=int, action="append", help="run only this index (repeatable)")
    ap.add_argument("--out", type=Path, default=Path("fault_campaign.json"), help="JSON results")
    ap.add_argument("--work", default=None, help="run directories (logs) (a temporary one)")
    ap.add_argument("--recheck", action="store_true",
                    help="no runs: check the recordings already in --work again (all its run_*)")
    args = ap.parse_args(argv)
    if args.recheck:
        dirs = sorted(Path(args.work).glob("run_*"))
        times = [(d / "launch.log").stat().st_mtime for d in dirs if (d / "launch.log").exists()]
        return report(args, [recheck(d) for d in dirs], max(times) - min(times) if times else 0.0)
    args.work = args.work or tempfile.mkdtemp(prefix="fault_campaign_")
    indices = args.only or list(range(args.runs))
    print(f"fault campaign: seed {args.seed}, {len(indices)} runs, {args.jobs} at a time, "
          f"{len(KINDS)} fault kinds; logs in {args.work}", flush=True)
    t0 = time.monotonic()
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(lambda i: run_one(args, i), indices))
    return report(args, results, time.monotonic() - t0)


def recheck(run_dir):
    """The verdict of a recorded run, checked again (its spec, recording.json and logs)."""
    spec = json.loads((run_dir / "spec.json").read_text())
    try:
        rec = json.loads((run_dir / "recording.json").read_text())
    except (OSError, ValueError) as exc:
        rec = f"recorder: {type(exc).__name__}: {exc}"
    res = check(spec, rec, run_dir)
    old = json.loads((run_dir / "result.json").read_text()) if (run_dir / "result.json").exists() else {}
    res["elapsed_s"] = old.get("elapsed_s")
    return res


def report(args, results, elapsed_s):
    """Print the table and the totals, write the JSON; 1 when an invariant failed."""
    text, rows, total = table(results)
    print(text)
    for mode in sorted({r["mode"] for r in results}):
        ages = [r.get("wd_worst_age_s") for r in results if r["mode"] == mode]
        ages = [a for a in ages if a is not None and math.isfinite(a)]
        print(f"{mode}: oldest measurement at a non-zero command {max(ages, default=0.0) * 1e3:.0f} ms "
              f"(limit {(TIMEOUT_S[mode] + PERIOD_S + SLACK_S) * 1e3:.0f} ms)")
        ages = [r.get("wd_odom_worst_age_s") for r in results if r["mode"] == mode]
        ages = [a for a in ages if a is not None and math.isfinite(a)]
        if ages:
            print(f"{mode}: oldest odometry at a non-zero command {max(ages) * 1e3:.0f} ms "
                  f"(limit {(ODOM_TIMEOUT_S + PERIOD_S + SLACK_S) * 1e3:.0f} ms, odom_watchdog)")
    print(f"{len(results)} runs in {elapsed_s / 60:.1f} min; "
          f"unsafe commands {total['unsafe']}, "
          f"watchdog misses {total['wd_miss']} (limit timeout + {PERIOD_S * 1e3:.1f} ms + slack "
          f"{SLACK_S * 1e3:g} ms)", flush=True)
    args.out.write_text(json.dumps({"seed": args.seed, "runs": len(results), "slack_s": SLACK_S,
                                    "rate_limit": RATE_LIMIT, "table": rows, "total": total,
                                    "results": results}, indent=1))
    bad = sum(total[k] for k in ("unsafe", "wd_miss", "tracebacks", "line_missing", "rate_over"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
