"""``rerecord_bags``: re-record the regression bags of ``test/bags/`` with the project's own graph.

Each case (:data:`CASES`) runs ``sim.launch`` (simulated TurtleBot3 Burger, simulated OptiTrack,
link, executor; its own ROS master on a free port) for ``duration_s`` seconds while ``rosbag
record`` writes only the topics the tests need, then copied bz2-compressed with ``odom`` thinned
(well under 1 MB). The executor's
parameters in force are read from the live parameter server and written next to the bag
(``NAME.json``, with the case and the run's metrics), so the replay tests use exactly them.

Before replacing a committed bag it says whether the controller's behaviour changed:

1. **Replay** (deterministic, the test ``test/unit/test_bag_replay.py``): the committed bag's
   delivered poses go through the *current* executor core; its commands are compared with the
   committed ``cmd_vel`` within :data:`trajectory_tracking.bag_replay` tolerances. A failure
   means the executor computes different commands from the same inputs: the behaviour changed.
2. **Metrics**: the new run's RMS, max and final error, transmissions and command rate against
   the committed run's, within :data:`METRIC_TOLERANCES` (the simulator is seeded, but the
   graph's timing differs between runs, so these agree only approximately).

Usage::

    rerecord_bags [--cases closed_loop,intermittent] [--out test/bags] [--check] [--duration S]

``--check`` records into a temporary directory and compares, without replacing anything.
Exit status 0, 1 when the behaviour changed (the bags are replaced unless ``--check``), 3 when
a case gave no replayable recording in :data:`ATTEMPTS` tries (that bag is kept), 2 on
error (no ROS, the graph did not run). Run it inside ``./rosenv`` (needs roslaunch and rosbag).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

ROOT = Path(__file__).resolve().parents[3]
BAG_DIR = ROOT / "test" / "bags"

#: The regression runs (named like their bags). ``controller`` (a registry name) and ``sim_args``
#: go to sim.launch; ``executor_extra`` to the executor.
CASES: Dict[str, Dict[str, Any]] = {
    "closed_loop": {
        "trajectory": "circle_tb3",
        "controller": "robust",
        "duration_s": 18.0,
        "sim_args": {"seed": "0", "start_dx": "0.05"},
    },
    "intermittent": {
        "trajectory": "circle_tb3",
        "controller": "intermittent",
        "duration_s": 18.0,
        "sim_args": {"seed": "0", "start_dx": "0.05"},
    },
}

#: Executor parameters for the recordings: a reference message (stamped with the executor's
#: clock) at every tick, so the replay knows each tick's time exactly; markers rare (not
#: needed); started by the service once the recorder is subscribed (the replay needs the start).
EXECUTOR_EXTRA = {
    "reference_rate_hz": 1000.0,
    "status_rate_hz": 10.0,
    "marker_rate_hz": 0.2,
    "start_on": "service",
}

#: Seconds recorded before the executor is started (so the bag holds the whole run from its start).
LEAD_S = 2.0

#: Topics recorded (what the report and the replays need).
TOPICS = [
    "/cmd_vel",
    "/odom",
    "/vrpn_client_node/zb/pose",
    "/vrpn_client_node/zc/pose",
    "/link/zb/pose",
    "/link/zc/pose",
    "/link/request",
    "/link/transmissions",
    "/executor/reference",
    "/executor/status",
    "/executor/status_json",
]

#: Recordings tried per case until one replays within tolerance (a loaded machine delays the
#: recorder, and a tick time or pose order it did not catch cannot be replayed exactly).
ATTEMPTS = 3

#: Topics thinned in the committed bags [Hz] (the simulator's ground truth comes at its own rate).
THIN_HZ = {"/odom": 20.0}

#: New run against committed run: |new - old| <= abs + rel * |old| for each metric.
METRIC_TOLERANCES: Dict[str, Tuple[float, float]] = {
    "rms_error_m": (0.003, 0.3),
    "max_error_m": (0.005, 0.3),
    "final_error_m": (0.005, 0.5),
    "transmissions": (3.0, 0.2),
}


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = int(s.getsockname()[1])
    s.close()
    return port


def _launch_text(case: Dict[str, Any], bag: Path) -> str:
    extra = "{" + ", ".join(f"{k}: {v}" for k, v in EXECUTOR_EXTRA.items()) + "}"
    args = {
        "trajectory": case["trajectory"],
        "controller": case["controller"],
        "record": "false",
        "output": "log",
        "executor_extra": extra,
        "output_dir": str(bag.parent / "run"),
    }
    args.update(case.get("sim_args", {}))
    arg_xml = "\n".join(f'    <arg name="{k}" value="{v}"/>' for k, v in args.items())
    return f"""<launch>
  <include file="$(find trajectory_tracking)/launch/sim.launch">
{arg_xml}
  </include>
  <node pkg="rosbag" type="record" name="regression_record" required="true" output="log"
        args="-O {bag} --duration={float(case["duration_s"]) + LEAD_S} {" ".join(TOPICS)}"/>
</launch>
"""


#: Calls executor/start (std_srvs/Trigger) in a child process (rosservice is not always installed).
_CALL_START = (
    "import rospy\n"
    "from std_srvs.srv import Trigger\n"
    "rospy.wait_for_service('/executor/start', 15)\n"
    "print(rospy.ServiceProxy('/executor/start', Trigger)())\n"
)


def _recording(env: Dict[str, str]) -> bool:
    """The recorder subscribes to cmd_vel and to the delivered poses."""
    for topic in ("/cmd_vel", "/link/zb/pose"):
        got = subprocess.run(["rostopic", "info", topic], env=env, capture_output=True, text=True, timeout=20)
        if "regression_record" not in got.stdout.split("Subscribers:")[-1]:
            return False
    return True


def record_case(
    name: str, case: Dict[str, Any], out_dir: Path, log: Any = None
) -> Tuple[Path, Dict[str, Any]]:
    """Run the graph for one case and record its bag into ``out_dir``.

    Returns:
        The bag and the executor's parameters read from the live parameter server.

    Raises:
        RuntimeError: roslaunch failed or no bag was written.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    raw = out_dir / f"{name}.raw.bag"
    bag = out_dir / f"{name}.bag"
    launch = out_dir / f"{name}.launch"
    launch.write_text(_launch_text(case, raw), encoding="utf-8")
    port = _free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}")
    logf = open(out_dir / f"{name}.log", "w", encoding="utf-8")
    proc = subprocess.Popen(
        ["roslaunch", "-p", str(port), str(launch)], stdout=logf, stderr=subprocess.STDOUT, env=env
    )
    params: Dict[str, Any] = {}
    started = False
    t_launch = time.monotonic()
    deadline = time.monotonic() + float(case["duration_s"]) + 60.0
    try:
        while proc.poll() is None and time.monotonic() < deadline:
            if not params:
                got = subprocess.run(
                    ["rosparam", "get", "/executor"], env=env, capture_output=True, text=True, timeout=20
                )
                if got.returncode == 0:
                    import yaml  # PyYAML ships with ROS (rosparam needs it)

                    loaded = yaml.safe_load(got.stdout)
                    if isinstance(loaded, dict) and "controller" in loaded:
                        params = loaded
            if params and not started and _recording(env) and time.monotonic() - t_launch > LEAD_S:
                got = subprocess.run(
                    [sys.executable, "-c", _CALL_START], env=env, capture_output=True, text=True, timeout=30
                )
                started = got.returncode == 0 and "success: True" in got.stdout
            time.sleep(0.2)
        if proc.poll() is None:
            proc.send_signal(2)
            proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        logf.close()
    if not raw.exists():
        tail = (out_dir / f"{name}.log").read_text(encoding="utf-8", errors="replace")[-3000:]
        raise RuntimeError(f"{name}: no bag written (roslaunch exit {proc.returncode}); log tail:\n{tail}")
    if not params:
        raise RuntimeError(f"{name}: could not read the executor's parameters from the parameter server")
    if not started:
        raise RuntimeError(f"{name}: the executor/start service did not start the run")
    from trajectory_tracking import bagio

    bagio.rewrite_bag(raw, bag, max_rate_hz=THIN_HZ, compression="bz2", overwrite=True)
    return bag, params


def compare_metrics(new: Dict[str, Any], old: Dict[str, Any]) -> List[str]:
    """Differences beyond :data:`METRIC_TOLERANCES`, as sentences (empty: within tolerance)."""
    out = []
    for key, (tol_abs, tol_rel) in METRIC_TOLERANCES.items():
        a, b = new.get(key), old.get(key)
        if a is None or b is None:
            if a != b:
                out.append(f"{key}: {b} -> {a}")
            continue
        if abs(a - b) > tol_abs + tol_rel * abs(b):
            out.append(f"{key}: {b:.4g} -> {a:.4g} (tolerance {tol_abs:g} + {tol_rel:g} x old)")
    return out


def replay_check(bag: Path, sidecar: Dict[str, Any]) -> Tuple[bool, Dict[str, Any]]:
    """Replay a bag through the current executor; True when within the replay tolerances."""
    from trajectory_tracking import bagio
    from trajectory_tracking.bag_replay import TOLERANCES, replay

    data = bagio.read_bag(bag)
    res = replay(data, sidecar["executor_params"], sidecar["case"]["trajectory"])
    s = res.summary()
    tol = TOLERANCES[sidecar["case"]["controller"]]
    ok = all(s[k] <= v for k, v in tol.items())
    s["tolerances"] = tol
    return ok, s


def main(argv: Optional[List[str]] = None) -> int:
    """Run the command; see the module docstring."""
    ap = argparse.ArgumentParser(
        prog="rerecord_bags",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--cases", default=",".join(CASES), help=f"comma-separated, of {', '.join(CASES)}")
    ap.add_argument("--out", default=str(BAG_DIR), help="where the committed bags live (default test/bags)")
    ap.add_argument("--check", action="store_true", help="record and compare only; replace nothing")
    ap.add_argument("--duration", type=float, help="override each case's duration [s]")
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.cases.split(",") if n.strip()]
    bad = [n for n in names if n not in CASES]
    if bad:
        print(f"error: unknown case(s) {', '.join(bad)}; known: {', '.join(CASES)}", file=sys.stderr)
        return 2
    if shutil.which("roslaunch") is None or shutil.which("rosbag") is None:
        print("error: roslaunch/rosbag not found: run inside ./rosenv", file=sys.stderr)
        return 2
    from trajectory_tracking import bagio, report

    out = Path(args.out)
    changed = False
    unreplayable: List[str] = []
    tmp = Path(tempfile.mkdtemp(prefix="rerecord_"))
    try:
        for name in names:
            case = dict(CASES[name])
            if args.duration:
                case["duration_s"] = args.duration
            old_bag = out / f"{name}.bag"
            verdict: List[str] = []
            if old_bag.exists() and old_bag.with_suffix(".json").exists():
                old_side = json.loads(old_bag.with_suffix(".json").read_text(encoding="utf-8"))
                ok, s = replay_check(old_bag, old_side)
                verdict.append(
                    f"{name}: replay of the committed bag through the current executor: "
                    f"{'same commands' if ok else 'DIFFERENT commands: the controller behaviour changed'} "
                    f"(|dv| max {s['dv_max']:.2e} m/s, p99 {s['dv_p99']:.2e}; "
                    f"|dw| max {s['dw_max']:.2e} rad/s, "
                    f"p99 {s['dw_p99']:.2e}; tolerances {s['tolerances']})"
                )
                changed |= not ok
            else:
                old_side = None
                verdict.append(f"{name}: no committed bag to compare with")
            print(
                f"{name}: recording {case['duration_s']:g} s of {case['controller']} on {case['trajectory']}"
                " ...",
                flush=True,
            )
            for attempt in range(1, ATTEMPTS + 1):
                try:
                    bag, params = record_case(name, case, tmp)
                except (RuntimeError, subprocess.SubprocessError, OSError) as exc:
                    print(f"error: {exc}", file=sys.stderr)
                    return 2
                probe = {"case": {"name": name, **case}, "executor_params": params}
                ok_probe, s_probe = replay_check(bag, probe)
                if ok_probe:
                    break
                print(
                    f"{name}: attempt {attempt}: the recording does not replay within tolerance "
                    f"(|dw| p50 {s_probe['dw_p50']:.1e}, p99 {s_probe['dw_p99']:.1e}: ticks or poses the "
                    f"recorder got late, a loaded machine)"
                    + ("; recording again" if attempt < ATTEMPTS else ""),
                    flush=True,
                )
            metrics = report.analyse(report.load_bag(bag)).metrics
            side = {
                "case": {"name": name, **case},
                "executor_params": params,
                "executor_extra": EXECUTOR_EXTRA,
                "topics": TOPICS,
                "metrics": metrics,
                "recorded": time.strftime("%Y-%m-%d %H:%M:%S"),
                "bytes": bag.stat().st_size,
            }
            ok_new, s_new = replay_check(bag, side)
            side["replay"] = s_new
            verdict.append(
                f"{name}: new run: RMS {metrics['rms_error_m']:.4f} m, max {metrics['max_error_m']:.4f} m, "
                f"final {metrics['final_error_m']:.4f} m, transmissions {metrics['transmissions']}, "
                f"{bag.stat().st_size / 1e3:.0f} kB; its own replay "
                f"{'within' if ok_new else 'OUTSIDE'} tolerance (|dv| max {s_new['dv_max']:.2e}, "
                f"|dw| max {s_new['dw_max']:.2e})"
            )
            if not ok_new:
                unreplayable.append(name)
            if old_side is not None:
                diffs = compare_metrics(metrics, old_side.get("metrics", {}))
                verdict.append(
                    f"{name}: metrics against the committed run: "
                    + ("within tolerance" if not diffs else "CHANGED: " + "; ".join(diffs))
                )
                changed |= bool(diffs)
            if not args.check and not ok_new:
                verdict.append(f"{name}: NOT replaced: no replayable recording in {ATTEMPTS} attempts "
                               "(the machine is too loaded; try again later)")
            elif not args.check:
                out.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(bag, out / f"{name}.bag")
                (out / f"{name}.json").write_text(
                    json.dumps(side, indent=2, allow_nan=False) + "\n", encoding="utf-8"
                )
                verdict.append(f"{name}: wrote {out / (name + '.bag')} and {name}.json")
            print("\n".join(verdict), flush=True)
            _ = bagio  # imported for the side effect of failing early without rosbags
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(
        "rerecord_bags: the controller's behaviour " + ("CHANGED (see above)" if changed else "is unchanged")
        + (f"; no replayable recording of {', '.join(unreplayable)}" if unreplayable else "")
    )
    if changed:
        return 1
    return 3 if unreplayable else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
