"""report: metrics and figures from synthetic bags and the thesis' hardware CSV (no ROS)."""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path
from typing import Optional, Tuple

import numpy as np
import pytest
from thesis_data import thesis_file  # test/unit/thesis_data.py

from trajectory_tracking import bagio, report
from trajectory_tracking.bagio import BagTopicMissingError, BagWriter
from trajectory_tracking.cli import hardware_to_bag
from trajectory_tracking.cli import report as report_cli

RATE = 120.0
T0 = 10.0  # bag start [s]
RUN_S = 6.0


OFFSET = 0.01  # constant error of the synthetic robot [m]


def circle(t: np.ndarray) -> np.ndarray:
    s = 0.1 * (t - T0)  # 0.1 rad/s on a 0.5 m circle: v_r = 0.05 m/s
    return np.stack([0.5 * np.cos(s), 0.5 * np.sin(s)], axis=-1)


def synthetic_bag(
    path: Path,
    *,
    over_limit: int = 0,
    bound: Optional[float] = 0.05,
    nan_cmd: bool = False,
    with_status: bool = True,
    with_reference: bool = True,
    controller: str = "robust",
    jitter_s: float = 0.0,
    over_v: float = 0.3,
    status_extra: Optional[dict] = None,
    reference_from_s: float = 0.0,
    offsets: Optional[Tuple[float, ...]] = None,
) -> Path:
    """A closed-loop-like run: reference at 120 Hz, robot 1 cm off it (along x), poses at 10 Hz."""
    rng = np.random.default_rng(3)
    with BagWriter(path, overwrite=True) as w:
        n_cmd = int(RUN_S * RATE)
        for i in range(n_cmd):
            t = T0 + i / RATE + (rng.uniform(-jitter_s, jitter_s) if 0 < i < n_cmd - 1 else 0.0)
            zr = circle(np.array(t))
            if with_reference and t >= T0 + reference_from_s:
                w.write_point(bagio.REFERENCE, t, float(zr[0]), float(zr[1]), stamp=t)
            v = 0.05
            if i < over_limit:
                v = over_v
            if nan_cmd and i == 5:
                v = math.nan
            w.write_twist(bagio.CMD_VEL, t, v, 0.1)
        for j in range(int(RUN_S * 10)):
            t = T0 + j / 10.0
            zr = circle(np.array(t))
            off = OFFSET if offsets is None else offsets[j % len(offsets)]
            w.write_pose(bagio.RAW_ZB, t + 0.002, float(zr[0]) + off, float(zr[1]), 0.0, stamp=t)
            w.write_pose(bagio.DELIVERED_ZB, t + 0.05, float(zr[0]) + off, float(zr[1]), 0.0, stamp=t)
            w.write_uint32(bagio.TRANSMISSIONS, t + 0.05, j + 1)
            if controller == "intermittent" and j % 5 == 0:
                w.write_header(bagio.REQUEST, t + 0.01)
            if with_status:
                st = {
                    "state": "running",
                    "controller": controller,
                    "e_norm": OFFSET,
                    "bound": bound,
                    "k": 1.0,
                    "m": 0.1,
                    "rate_hz": RATE,
                    "transmissions_used": j + 1,
                }
                st.update(status_extra or {})
                w.write_string(bagio.STATUS, t + 0.001, json.dumps(st))
    return path


def test_metrics_of_a_known_run(tmp_path: Path) -> None:
    bag = report.load_bag(synthetic_bag(tmp_path / "run.bag"))
    rep = report.analyse(bag, report.ReportParams(epsilon_m=0.02))
    m = rep.metrics
    assert m["controller"] == "robust"
    assert m["rms_error_m"] == pytest.approx(OFFSET, abs=1e-6)
    assert m["max_error_m"] == pytest.approx(OFFSET, abs=1e-6)
    assert m["final_error_m"] == pytest.approx(OFFSET, abs=1e-6)
    assert m["fraction_within_epsilon"] == pytest.approx(1.0)
    assert m["bound_violations"] == 0 and m["bound_samples"] > 50
    assert m["limit_violations"]["total"] == 0
    assert m["velocity_bound_violations"]["checked"] and m["velocity_bound_violations"]["total"] == 0
    assert m["transmissions"] == 60 and m["transmissions_source"] == bagio.TRANSMISSIONS
    rate = m["command_rate"]
    assert rate["achieved_hz"] == pytest.approx(RATE, rel=1e-6)
    assert rate["jitter_ms"]["max"] < 1e-3
    assert rep.violations == 0
    # ε below the error: never within
    m2 = report.analyse(bag, report.ReportParams(epsilon_m=0.005)).metrics
    assert m2["fraction_within_epsilon"] == 0.0
    json.dumps(m, allow_nan=False)


def test_rms_max_final_of_a_varying_error(tmp_path: Path) -> None:
    # errors alternating 1 and 3 cm: RMS sqrt(5) cm (the mean |e| would be 2 cm), max 3, final 3
    bag = report.load_bag(synthetic_bag(tmp_path / "vary.bag", offsets=(0.01, 0.03), bound=None))
    m = report.analyse(bag).metrics
    assert m["rms_error_m"] == pytest.approx(math.sqrt(5e-4), rel=1e-3)
    assert m["max_error_m"] == pytest.approx(0.03, abs=1e-6)
    assert m["final_error_m"] == pytest.approx(0.03, abs=1e-6)


def test_limit_bound_and_velocity_bound_violations(tmp_path: Path) -> None:
    bag = report.load_bag(synthetic_bag(tmp_path / "bad.bag", over_limit=7, bound=0.004))
    rep = report.analyse(bag)
    m = rep.metrics
    assert m["limit_violations"]["v"] == 7 and m["limit_violations"]["w"] == 0
    # v_r + k min(m, e) = 0.05 + 0.01 < 0.3: the same commands break (2.15), except the first,
    # sent before the first status (no e_norm known yet: not checked)
    assert m["velocity_bound_violations"]["v"] == 6
    # error 1 cm > bound 4 mm + tolerance 5 mm
    assert m["bound_violations"] == m["bound_samples"] > 0
    assert m["max_error_over_bound_m"] == pytest.approx(OFFSET - 0.004, abs=1e-6)
    assert rep.violations == 7 + 6 + m["bound_violations"]
    loose = report.analyse(bag, report.ReportParams(bound_tolerance_m=0.01)).metrics
    assert loose["bound_violations"] == 0


def test_commands_before_the_first_reference_are_not_checked(tmp_path: Path) -> None:
    # the executor's first ticks come before its first /executor/reference: v_r is unknown there,
    # not 0 (0 would make v = v_r = 0.05 m/s exceed k min(m, e) = 0.01 m/s: 24 false violations)
    late = 0.2  # [s] the reference starts this long after the first command
    bag = report.load_bag(synthetic_bag(tmp_path / "late_ref.bag", reference_from_s=late))
    vb = report.analyse(bag).metrics["velocity_bound_violations"]
    assert vb["checked"] and vb["total"] == 0
    # a real violation after the first reference is still caught
    bad = report.load_bag(synthetic_bag(tmp_path / "late_bad.bag", reference_from_s=late, over_limit=40))
    vb_bad = report.analyse(bad).metrics["velocity_bound_violations"]
    assert vb_bad["v"] == 40 - round(late * RATE)


def test_jitter_is_measured(tmp_path: Path) -> None:
    bag = report.load_bag(synthetic_bag(tmp_path / "jit.bag", jitter_s=0.001))
    rate = report.analyse(bag).metrics["command_rate"]
    assert 0.2 < rate["jitter_ms"]["p50"] < 1.2
    assert rate["jitter_ms"]["max"] <= 2.0 + 1e-6


def test_intermittent_skips_2_15_and_counts_requests(tmp_path: Path) -> None:
    bag = report.load_bag(synthetic_bag(tmp_path / "int.bag", controller="intermittent"))
    m = report.analyse(bag).metrics
    assert m["requests"] == 12
    assert not m["velocity_bound_violations"]["checked"]
    assert "intermittent" in m["velocity_bound_violations"]["reason"]


# what the executor's status carries since STATUS_PARAMS (trajectory_tracking.executor)
NOISE = {"noise_v_max_mps": 0.01, "noise_w_max_radps": 0.1, "p": 0.25}
ETA1 = math.sqrt(0.01**2 + (0.0476 * 0.1) ** 2)  # η₁ with ℓ = 0.0476 (the default, not in these statuses)
V_R = 0.05  # the synthetic circle's speed


def test_intermittent_velocity_bound_4_25_from_the_status(tmp_path: Path) -> None:
    """(4.25): |v| ≤ v_r + η₁/p̄ with p̄ = min(p, 0.99) a lower bound on p_k, checked from the status."""
    # 7 commands at 0.3 m/s > v_r + η₁/p = 0.094 m/s: 6 break it (the first precedes any status)
    bag = report.load_bag(synthetic_bag(tmp_path / "i1.bag", controller="intermittent", over_limit=7,
                                        status_extra=NOISE))
    rep = report.analyse(bag)
    vb = rep.metrics["velocity_bound_violations"]
    assert vb["checked"] and vb["law"] == "(4.25)", vb
    assert vb["v"] == 6 and vb["w"] == 0
    assert vb["p_bar"] == 0.25 and vb["eta1_mps"] == pytest.approx(ETA1)
    assert vb["u_max_mps"] == pytest.approx(ETA1 / 0.25)
    assert rep.violations == 7 + 6  # with the 7 limit violations (v_max 0.22)
    ok = ~np.isnan(rep.series.v_bound)
    assert np.allclose(rep.series.v_bound[ok], V_R + ETA1 / 0.25, atol=1e-6)
    assert np.allclose(rep.series.w_bound[ok], (V_R + ETA1 / 0.25) / 0.0476, atol=1e-4)
    assert rep.series.velocity_law == "(4.25)"
    # just under the bound: no violation. A p̄ read as an *upper* bound of p_k (0.99) would give
    # v_r + η₁/0.99 = 0.061 m/s and flag these
    under = V_R + ETA1 / 0.25 - 0.001
    bag = report.load_bag(synthetic_bag(tmp_path / "i2.bag", controller="intermittent", over_limit=30,
                                        over_v=under, status_extra=NOISE))
    vb = report.analyse(bag).metrics["velocity_bound_violations"]
    assert vb["checked"] and vb["total"] == 0, vb
    # 5 mm/s over it (beyond the 2 mm/s slack): broken
    bag = report.load_bag(synthetic_bag(tmp_path / "i3.bag", controller="intermittent", over_limit=30,
                                        over_v=under + 0.006, status_extra=NOISE))
    assert report.analyse(bag).metrics["velocity_bound_violations"]["v"] == 29
    # p = 0: p_k has no positive lower bound, (4.25) does not exist: not checked, said so
    bag = report.load_bag(synthetic_bag(tmp_path / "i4.bag", controller="intermittent", over_limit=7,
                                        status_extra={**NOISE, "p": 0.0}))
    vb = report.analyse(bag).metrics["velocity_bound_violations"]
    assert not vb["checked"] and "does not exist" in vb["reason"] and "p_bar" in vb["reason"]


def test_intermittent_bound_parameters_from_the_caller_and_status_parameters_used(tmp_path: Path) -> None:
    # an old bag (no noise bounds in the status): the caller can give them
    bag = report.load_bag(synthetic_bag(tmp_path / "old.bag", controller="intermittent", over_limit=7))
    vb = report.analyse(bag).metrics["velocity_bound_violations"]
    assert not vb["checked"] and "noise_v_max_mps" in vb["reason"]
    vb = report.analyse(bag, report.ReportParams(**NOISE)).metrics["velocity_bound_violations"]
    assert vb["checked"] and vb["v"] == 6
    # the status' ε, limits and ℓ are used (no default, no note)
    extra = {**NOISE, "epsilon_m": 0.02, "v_max_mps": 0.5, "w_max_radps": 3.0, "l_m": 0.1, "delay_s": 0.1}
    bag = report.load_bag(synthetic_bag(tmp_path / "new.bag", controller="intermittent", over_limit=7,
                                        status_extra=extra))
    rep = report.analyse(bag)
    m = rep.metrics
    assert (m["epsilon_m"], m["v_max_mps"], m["w_max_radps"], m["l_m"]) == (0.02, 0.5, 3.0, 0.1)
    assert not any(n.startswith(("epsilon_m", "v_max_mps", "w_max_radps", "l_m")) for n in rep.notes)
    assert m["limit_violations"]["total"] == 0  # 0.3 m/s < 0.5 m/s
    eta = math.sqrt(0.01**2 + (0.1 * 0.1) ** 2)
    assert m["velocity_bound_violations"]["eta1_mps"] == pytest.approx(eta)
    # the caller's value wins over the status'
    assert report.analyse(bag, report.ReportParams(epsilon_m=0.07)).metrics["epsilon_m"] == 0.07


def test_no_status_uses_defaults_and_says_so(tmp_path: Path) -> None:
    bag = report.load_bag(synthetic_bag(tmp_path / "nost.bag", with_status=False))
    rep = report.analyse(bag)
    assert rep.metrics["epsilon_m"] == report.DEFAULTS["epsilon_m"]
    assert any("epsilon_m" in n for n in rep.notes)
    assert rep.metrics["bound_samples"] == 0


def test_missing_reference_is_a_clear_error(tmp_path: Path) -> None:
    p = synthetic_bag(tmp_path / "noref.bag", with_reference=False)
    with pytest.raises(BagTopicMissingError, match="/executor/reference"):
        report.load_bag(p)


def test_figures_are_written(tmp_path: Path) -> None:
    bag = report.load_bag(synthetic_bag(tmp_path / "fig.bag", controller="intermittent"))
    files = report.write_figures(report.analyse(bag), tmp_path / "out")
    names = sorted(f.name for f in files)
    assert names == [
        "report.png",
        "report_error.png",
        "report_path.png",
        "report_triggers.png",
        "report_velocity.png",
    ]
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 5000


# ---------------------------------------------------------------------------- the command
def test_cli_ok_and_fail_on_violation(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = synthetic_bag(tmp_path / "good.bag")
    assert report_cli.main([str(good), "--out", str(tmp_path / "g"), "--no-figures"]) == 0
    metrics = json.loads((tmp_path / "g" / "metrics.json").read_text())
    assert metrics["rms_error_m"] == pytest.approx(OFFSET, abs=1e-6)
    assert (
        report_cli.main([str(good), "--out", str(tmp_path / "g"), "--no-figures", "--fail-on-violation"]) == 0
    )
    bad = synthetic_bag(tmp_path / "bad.bag", over_limit=3)
    assert report_cli.main([str(bad), "--out", str(tmp_path / "b"), "--no-figures"]) == 0
    assert (
        report_cli.main([str(bad), "--out", str(tmp_path / "b"), "--no-figures", "--fail-on-violation"]) == 1
    )
    err = capsys.readouterr().err
    assert "violation" in err and "Traceback" not in err


def test_cli_default_out_dir_next_to_bag(tmp_path: Path) -> None:
    good = synthetic_bag(tmp_path / "run_1.bag")
    assert report_cli.main([str(good), "--quiet"]) == 0
    assert (tmp_path / "run_1" / "metrics.json").exists()
    assert (tmp_path / "run_1" / "report.png").exists()


@pytest.mark.parametrize("case", ["nan", "missing", "unreadable", "absent", "epsilon"])
def test_cli_errors_exit_2_without_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str
) -> None:
    if case == "nan":
        p = synthetic_bag(tmp_path / "nan.bag", nan_cmd=True)
        want = "non-finite"
    elif case == "missing":
        p = synthetic_bag(tmp_path / "noref.bag", with_reference=False)
        want = "/executor/reference"
    elif case == "unreadable":
        p = tmp_path / "junk.bag"
        p.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 64)
        want = "not a readable ROS 1 bag"
    elif case == "absent":
        p = tmp_path / "absent.bag"
        want = "no such file"
    else:
        p = synthetic_bag(tmp_path / "e.bag")
        assert report_cli.main([str(p), "--epsilon", "-1"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and "--epsilon" in err and "must be a finite number > 0" in err
        assert err.count("\n") == 1  # one line: no usage text
        return
    assert report_cli.main([str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and want in err and "Traceback" not in err
    assert err.count("\n") == 1


def test_cli_runs_as_a_script_without_ros(tmp_path: Path) -> None:
    """``scripts/report`` with the venv only: no ROS path, no ROS modules imported."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    good = synthetic_bag(tmp_path / "s.bag")
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS")}
    env["PYTHONPATH"] = str(root / "src")
    code = (
        "import runpy, sys; sys.argv = ['report', {!r}, '--no-figures', '--quiet']; "
        "sys.modules['rospy'] = None; sys.modules['rosbag'] = None; "
        "runpy.run_path({!r}, run_name='__main__')"
    ).format(str(good), str(root / "scripts" / "report"))
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


# ---------------------------------------------------------------------------- hardware CSV
def test_hardware_csv_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2,3\n4,5,6\n")
    assert hardware_to_bag.main([str(bad), str(tmp_path / "o.bag")]) == 2
    assert "need 3 rows" in capsys.readouterr().err
    bad.write_text("1,2,3\n4,nan,6\n7,8,9\n")
    assert hardware_to_bag.main([str(bad), str(tmp_path / "o.bag")]) == 2
    assert "sample 2" in capsys.readouterr().err
    bad.write_text("1,2\n4,x\n7,8\n")
    assert hardware_to_bag.main([str(bad), str(tmp_path / "o.bag")]) == 2
    assert "row 2" in capsys.readouterr().err
    assert hardware_to_bag.main([str(tmp_path / "absent.csv"), str(tmp_path / "o.bag")]) == 2
    capsys.readouterr()
    assert hardware_to_bag.main([str(bad), str(tmp_path / "o.bag"), "--rate-hz", "0"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "--rate-hz" in err and err.count("\n") == 1


def test_hardware_csv_synthetic_round_trip(tmp_path: Path) -> None:
    csv = tmp_path / "hw.csv"
    n = 50
    x = np.linspace(0, 0.5, n)
    th = np.full(n, 0.2)
    csv.write_text("\n".join(",".join(f"{v:.6f}" for v in row) for row in (x, np.zeros(n), th)) + "\n")
    out = tmp_path / "hw.bag"
    info = hardware_to_bag.convert(str(csv), str(out), rate_hz=20.0, start_s=2.0, l_m=0.05)
    assert info["samples"] == n and info["duration_s"] == pytest.approx((n - 1) / 20.0)
    bag = bagio.read_bag(out)
    zb = bag[bagio.RAW_ZB]
    np.testing.assert_allclose(zb.t, 2.0 + np.arange(n) / 20.0)
    np.testing.assert_allclose(zb["x"], x, atol=1e-6)
    np.testing.assert_allclose(zb["yaw"], 0.2, atol=1e-6)
    zc = bag[bagio.RAW_ZC]
    np.testing.assert_allclose(zc["x"], x - 0.05 * math.cos(0.2), atol=1e-6)
    assert bag[bagio.STATUS].msgtype == "trajectory_tracking/msg/TrackingStatus"


def test_hardware_csv_typed_status(tmp_path: Path) -> None:
    """The status is the typed one, with the hardware run's controller, and report reads k, m, ℓ from it."""
    from trajectory_tracking.controllers import registry

    csv = tmp_path / "hw.csv"
    n = 40
    x = np.linspace(0, 0.4, n)
    rows = (x, np.zeros(n), np.zeros(n))
    csv.write_text("\n".join(",".join(f"{v:.6f}" for v in row) for row in rows) + "\n")
    ref = tmp_path / "line.csv"  # the samples' own path, at the default 33.3 Hz
    ref.write_text("t,x,y\n" + "".join(f"{i * 0.03:.6f},{v:.6f},0\n" for i, v in enumerate(x)))
    out = tmp_path / "hw.bag"
    hardware_to_bag.convert(str(csv), str(out), trajectory=str(ref), l_m=0.051, k=2.5, m=0.12, epsilon_m=0.03)
    bag = bagio.read_bag(out)
    st = bag[bagio.STATUS]
    assert st.msgtype == "trajectory_tracking/msg/TrackingStatus" and len(st.records) == 1
    rec = st.records[0]
    assert rec["controller"] == hardware_to_bag.HARDWARE_CONTROLLER
    law = registry.get(rec["controller"])  # (2.7) on the measured heading, every pose streamed
    assert law.measures.heading == "true" and not law.measures.triggers and law.measures.position
    assert rec["state"] == "running" and "hardware" in rec["reason"] and "mode" not in rec
    assert rec["k"] == pytest.approx(2.5) and rec["m"] == pytest.approx(0.12)
    assert "mode" not in json.loads(bag[bagio.STATUS_JSON].text[0])
    _, statuses = bagio.status_dicts(bag)
    assert statuses[0]["l_m"] == pytest.approx(0.051) and statuses[0]["transmissions_used"] is None
    loaded = report.load_bag(out)
    t_cmd = 1.0 + np.arange(n) / 33.3  # commands within the run, so (2.15) gets the status' k, m
    loaded.data[bagio.CMD_VEL] = bagio.TopicData(
        bagio.CMD_VEL, "geometry_msgs/msg/Twist", t_cmd, fields={"v": np.full(n, 0.05), "w": np.zeros(n)})
    m = report.analyse(loaded).metrics
    assert m["controller"] == hardware_to_bag.HARDWARE_CONTROLLER
    assert m["velocity_bound_violations"]["law"] == "(2.15)", m["velocity_bound_violations"]
    assert m["l_m"] == pytest.approx(0.051) and m["epsilon_m"] == pytest.approx(0.03)
    assert m["transmissions"] is None and m["transmissions_source"] == "none"
    assert not any(note.startswith(("l_m", "epsilon_m")) for note in m["notes"])


@pytest.mark.thesis_data
def test_thesis_hardware_run_through_the_report(tmp_path: Path) -> None:
    hw = thesis_file("hardware_results.csv")
    logo = thesis_file("logo.csv")
    # the logo as the real run followed it: one sample per 0.03 s step of the thesis' loop at
    # 0.05 m/s (5059 steps), the transform given with the thesis' data, gains k = 2, m = 0.1
    from trajectory_tracking.experiments.exp12 import hardware_reference
    from trajectory_tracking.trajectory import import_thesis_csv

    raw = import_thesis_csv(logo, h=0.08, scale=1.5 / 1000, offset=(-1.5 / 2 * 1.1, -1.5 / 2 * 0.96))
    ref = hardware_reference(raw, 5059)
    ref_csv = tmp_path / "logo.csv"
    ref.save_csv(ref_csv)
    # the default reading: one sample per 0.03 s step -> 5058 periods = 151.7 s
    out = tmp_path / "hw.bag"
    info = hardware_to_bag.convert(str(hw), str(out), trajectory=str(ref_csv))
    assert info["samples"] == 5059 and info["duration_s"] == pytest.approx(5058 * 0.03, rel=1e-3)
    rep = report.analyse(report.load_bag(out))
    m = rep.metrics
    assert m["samples"] > 5000
    # measured: RMS 0.39 cm, max 3.18 cm (the start), final 0.62 cm
    assert m["rms_error_m"] < 0.006 and m["max_error_m"] < 0.035 and m["final_error_m"] < 0.01
    assert m["transmissions"] is None and m["command_rate"]["achieved_hz"] is None
    assert m["controller"] == hardware_to_bag.HARDWARE_CONTROLLER and m["l_m"] == hardware_to_bag.HARDWARE_L_M
    files = report.write_figures(rep, tmp_path / "fig")
    assert len(files) == 5


# ---------------------------------------------------------------------------- launch files
@pytest.mark.ros
@pytest.mark.parametrize("launch,args,want", [
    ("record.launch", ["bag_dir:=/tmp/bags", "prefix:=lab", "sim:=false"],
     ["/cmd_vel", "/link/zb/pose", "/vrpn_client_node/zc/pose", "/link/request", "/link/transmissions",
      "/executor/reference", "/executor/status", "/executor/tick"]),
    ("record.launch", [], ["/odom", "/tf"]),
    ("replay.launch", ["bag:=/tmp/run.bag", "loop:=true"], ["--clock", "-l", "/tmp/run.bag"]),
])
def test_launch_files_parse(launch: str, args: list, want: list, monkeypatch: pytest.MonkeyPatch) -> None:
    """The launch files resolve with roslaunch's own parser (skipped without roslaunch)."""
    rl_config = pytest.importorskip("roslaunch.config", reason="roslaunch (ROS) is not installed")
    root = Path(__file__).resolve().parents[2]
    path = root / "launch" / launch
    monkeypatch.setattr(sys, "argv", ["roslaunch", str(path), *args])  # roslaunch reads name:=value there
    config = rl_config.load_config_default([str(path)], None, verbose=False)
    node = next(n for n in config.nodes if n.package == "rosbag")
    words = node.args.split()
    for w in want:
        assert w in words, (w, node.args)
    if launch == "record.launch":
        assert node.type == "record" and "/tmp/bags" in node.launch_prefix if args else True
        if "sim:=false" in args:
            assert "/odom" not in words and "lab" in node.launch_prefix
    else:
        assert config.params["/use_sim_time"].value is True
