"""The typed status (msg/TrackingStatus.msg): conversion, bags with it, and old bags with JSON.

Without ROS: the conversion both ways, the .msg file against :data:`status_fields.FIELDS`,
bags written and read with rosbags, the report of a committed (JSON status) regression bag
against the same bag converted to the typed status, and ``test/bags/typed_status.bag`` (a
``sim.launch record:=true`` run of ``circle_tb3`` with the typed status, thinned: see
docs/README_bags.md) through the report and the status plot. The tests marked ``ros`` also check the
genpy class built by message_generation and ``rostopic echo -p`` (one column per field).
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Dict, List, Optional

import numpy as np
import pytest

from trajectory_tracking import bagio, report, status_fields
from trajectory_tracking.bag_replay import recorded_status
from trajectory_tracking.cli import report as report_cli
from trajectory_tracking.status_fields import FIELDS, MSG_TYPE, fill, message_values, parse_msg, to_status
from trajectory_tracking.status_plot import plot_status, status_series

REPO = Path(__file__).resolve().parents[2]
MSG = REPO / "msg" / "TrackingStatus.msg"
OLD_BAGS = [REPO / "test" / "bags" / f"{n}.bag" for n in ("closed_loop", "intermittent")]
TYPED_BAG = REPO / "test" / "bags" / "typed_status.bag"
ECHO_TIMEOUT_S = 60.0
MIN_STATUSES = 100  # a recorded run has hundreds of statuses (10 Hz)
BOUND_TOLERANCE_M = 1e-9  # the executor's e_norm against its own bound: float rounding only

STATUS: Dict[str, Any] = {
    "state": "running", "reason": "tracking", "error": None, "controller": "intermittent",
    "heading_source": "orientation", "t": 3.25, "t_start_ros": 12.5, "segment": 1, "e_norm": 0.012,
    "bound": 0.04, "k": 1.3, "m": 0.08, "v": 0.1, "w": -0.2, "saturated": True, "commands": 400,
    "saturated_commands": 7, "velocity_limit_violations": 0, "transmissions_used": 9, "triggers": 9,
    "requests": 10, "next_trigger_ros": 16.0, "poses_received": 40, "poses_accepted": 39,
    "rejected_poses": 1, "last_pose_age_s": 0.031, "clock_offset_s": None, "stale_events": 0,
    "time_resets": 0, "internal_errors": 0, "rate_hz": 120.0, "rate_hz_achieved": 119.9,
    "period_jitter_ms_p50": 0.02, "period_jitter_ms_p99": 0.3, "period_jitter_ms_max": 1.1,
    "latency_ms_p50": 0.4, "latency_ms_p99": 1.2, "loop_behind_ms": 0.0, "loop_resyncs": 0,
    "loop_dropped_ticks": 0, "pull_ins": 3,
    "estimator": "ekf:use_yaw=1", "estimator_running": True, "estimate_has_covariance": True,
    "estimate_sigma_x_m": 4e-4, "estimate_sigma_y_m": 3e-4, "estimate_sigma_theta_rad": 0.006,
    "estimate_cov_xy_m2": -2e-8, "estimator_fused": 350, "estimator_rejected_gate": 2, "estimator_too_old": 1,
    "estimator_dropped": 12, "estimator_not_news": 0,
    "has_tube": True, "tube_m": 0.031, "tube_probability": 0.99,
}
COV_KEYS = [f.key for f in FIELDS if f.present == "has_covariance"]  # the estimator's covariance figures


def test_fields_are_the_msg_file() -> None:
    """One entry of FIELDS per field of the .msg file, same order, same type; header first."""
    fields = parse_msg(MSG.read_text(encoding="utf-8"))
    assert fields[0] == ("std_msgs/Header", "header")
    assert fields[1:] == [(f.kind, f.name) for f in FIELDS]
    assert status_fields.msg_definition() == MSG.read_text(encoding="utf-8")


def test_every_field_is_written_and_read_back() -> None:
    msg = fill(SimpleNamespace(), STATUS)
    assert set(vars(msg)) == {f.name for f in FIELDS}
    back = to_status(msg)
    for f in FIELDS:
        want = STATUS.get(f.key)
        if f.name == "e_upper":
            want = STATUS["bound"]  # intermittent: the bound in force is e_upper (4.14)
        assert back[f.key] == want, f.name


@pytest.mark.parametrize("value", [None, math.nan, math.inf, -math.inf, "x", True])
def test_not_available_is_nan_and_counts_are_zero(value: Any) -> None:
    vals = message_values({f.key: value for f in FIELDS if f.kind in ("float64", "uint32")})
    for f in FIELDS:
        if f.present:  # never NaN: 0, and has_covariance false
            assert vals[f.name] == 0.0 and vals[f.present] is False, f.name
        elif f.kind == "float64":
            assert math.isnan(vals[f.name]), f.name
        elif f.kind == "uint32":
            assert vals[f.name] == 0, f.name
        elif f.kind == "string":
            assert vals[f.name] == ""
    assert math.isnan(message_values({"controller": "robust", "bound": 0.1})["e_upper"])


def test_the_estimator_fields_are_never_nan() -> None:
    """Without an estimator, or one without a covariance: "", false, 0; one figure missing: none."""
    for st in ({"state": "running"}, {"estimator": "orientation", "estimator_running": True,
                                      "estimate_sigma_x_m": None, "estimator_not_news": 4},
               {**STATUS, "estimate_cov_xy_m2": math.nan}):
        vals = message_values(st)
        assert all(math.isfinite(vals[f.name]) for f in FIELDS if f.kind == "float64" and f.present)
        assert vals["has_covariance"] is False and vals["sigma_x_m"] == 0.0
        back = to_status(fill(SimpleNamespace(), st))
        assert all(back[k] is None for k in COV_KEYS)
    vals = message_values({"estimator": "orientation", "estimator_running": True, "estimator_not_news": 4})
    assert (vals["estimator"], vals["estimator_running"], vals["estimator_not_news"]) == \
        ("orientation", True, 4)
    assert message_values({"state": "running"})["estimator"] == ""
    vals = message_values(STATUS)
    assert vals["has_covariance"] and vals["sigma_theta_rad"] == 0.006 and vals["cov_xy_m2"] == -2e-8


def test_a_field_an_older_message_lacks_is_left_to_the_json() -> None:
    """to_status leaves out what the message has not: status_dicts keeps the JSON's value."""
    back = to_status(SimpleNamespace(state="running", e_norm=0.01))
    assert back == {"state": "running", "e_norm": 0.01}


@pytest.mark.parametrize("value,want", [(-3, 0), (2**40, 2**32 - 1), (5.0, 5)])
def test_counts_are_uint32(value: float, want: int) -> None:
    assert message_values({"commands": value})["commands"] == want


def test_error_message_goes_to_reason() -> None:
    assert message_values({"state": "error", "error": "~k: must be > 0"})["reason"] == "~k: must be > 0"


def _typed_bag(path: Path, statuses: List[Dict[str, Any]]) -> Path:
    with bagio.BagWriter(path, overwrite=True) as w:
        for i, st in enumerate(statuses):
            t = 1.0 + 0.1 * i
            w.write_status(t, st, stamp=t)
            w.write_string(bagio.STATUS_JSON, t + 1e-4, json.dumps({**st, "epsilon_m": 0.03}), latching=True)
    return path


def test_a_typed_bag_reads_without_ros_and_nan_is_not_an_error(tmp_path: Path) -> None:
    early = {"state": "waiting", "controller": "robust"}  # every number not available yet
    bag = bagio.read_bag(_typed_bag(tmp_path / "s.bag", [early, {**STATUS, "controller": "robust"}]))
    st = bag[bagio.STATUS]
    assert st.msgtype == MSG_TYPE
    assert math.isnan(st["e_norm"][0]) and st["e_norm"][1] == pytest.approx(0.012)
    assert st["transmissions"].tolist() == [0.0, 9.0]
    t, dicts = bagio.status_dicts(bag)
    assert t.tolist() == pytest.approx([1.0, 1.1])
    assert len(dicts) == 2 and dicts[1]["epsilon_m"] == 0.03  # the JSON's keys under the typed ones
    assert dicts[1]["ros_time"] == pytest.approx(1.1)
    assert recorded_status(bag)[0]["state"] == "waiting"


def test_a_count_the_json_gives_as_null_stays_not_available(tmp_path: Path) -> None:
    """A uint32 field cannot say "not available" (0 on the wire): the JSON's explicit null wins."""
    path = tmp_path / "c.bag"
    with bagio.BagWriter(path) as w:
        st = {"state": "running", "controller": "continuous", "transmissions_used": None, "commands": 3}
        w.write_status(1.0, st)
        w.write_string(bagio.STATUS_JSON, 1.0, json.dumps(st), latching=True)
    d = bagio.status_dicts(bagio.read_bag(path))[1][0]
    assert d["transmissions_used"] is None and d["commands"] == 3 and d["triggers"] == 0


def test_a_bag_with_another_version_of_the_message_reads(tmp_path: Path) -> None:
    """An older TrackingStatus (other fields, other MD5) deserializes with the bag's definition."""
    from rosbags.typesys import Stores, get_typestore

    old_def = "std_msgs/Header header\nstring state\nfloat64 e_norm\nfloat64 bound\n"
    store = get_typestore(Stores.ROS1_NOETIC)
    bagio.register_msg(store, old_def, MSG_TYPE)
    rb = bagio._serde()
    path = tmp_path / "old_typed.bag"
    writer = rb.Writer(path)
    writer.open()
    conn = writer.add_connection(bagio.STATUS, MSG_TYPE, typestore=store)
    T = store.types
    stamp = T["builtin_interfaces/msg/Time"](sec=1, nanosec=0)
    hdr = T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id="w")
    msg = T[MSG_TYPE](header=hdr, state="running", e_norm=0.02, bound=math.nan)
    writer.write(conn, 1_000_000_000, bytes(store.serialize_ros1(msg, MSG_TYPE)))
    writer.close()
    d = bagio.status_dicts(bagio.read_bag(path))[1][0]
    assert d["state"] == "running" and d["e_norm"] == 0.02 and d["bound"] is None


def _to_typed(src: Path, dst: Path) -> None:
    """Copy a bag, its JSON ``/executor/status`` turned into TrackingStatus + ``status_json``."""
    rb = bagio._serde()
    reader = rb.Reader(src)
    reader.open()
    writer = rb.Writer(dst)
    writer.open()
    out = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=getattr(c.msgdef, "data", c.msgdef),
                                       md5sum=c.digest)
           for c in reader.connections if bagio.normalize_topic(c.topic) != bagio.STATUS}
    typed = writer.add_connection(bagio.STATUS, MSG_TYPE, typestore=rb.typestore, latching=1)
    js = writer.add_connection(bagio.STATUS_JSON, "std_msgs/msg/String", typestore=rb.typestore, latching=1)
    T = rb.types
    for c, ts, raw in reader.messages():
        if c.id in out:
            writer.write(out[c.id], ts, raw)
            continue
        d = json.loads(rb.typestore.deserialize_ros1(raw, c.msgtype).data)
        sec = math.floor(d["ros_time"])
        stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((d["ros_time"] - sec) * 1e9) % 10**9)
        hdr = T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id="world")
        msg = T[MSG_TYPE](header=hdr, **message_values(d))
        writer.write(typed, ts, bytes(rb.typestore.serialize_ros1(msg, MSG_TYPE)))
        writer.write(js, ts + 1000, raw)
    writer.close()
    reader.close()


@pytest.mark.parametrize("old", OLD_BAGS, ids=lambda p: p.stem)
def test_old_json_bags_still_report_and_a_typed_copy_reports_the_same(old: Path, tmp_path: Path) -> None:
    """The committed bags have the JSON String status; their report (bound, (2.15)/(4.25) from
    the status' k, m, parameters) is the same as that of a copy with the typed status."""
    assert bagio.bag_topics(old)[bagio.STATUS][0] == "std_msgs/msg/String"
    r_old = report.analyse(report.load_bag(old))
    assert r_old.series.t_status.size > 100 and not any("no /executor/status" in n for n in r_old.notes)
    new = tmp_path / "typed.bag"
    _to_typed(old, new)
    assert bagio.bag_topics(new)[bagio.STATUS][0] == MSG_TYPE
    r_new = report.analyse(report.load_bag(new))
    m_old, m_new = ({k: v for k, v in r.metrics.items() if k != "bag"} for r in (r_old, r_new))
    assert json.dumps(m_new, sort_keys=True) == json.dumps(m_old, sort_keys=True)
    assert r_new.notes == r_old.notes


@pytest.mark.ros
def test_genpy_class_round_trips() -> None:
    """message_generation's class (devel space) carries every field through serialization."""
    pytest.importorskip("genpy")
    try:
        from trajectory_tracking.msg import TrackingStatus
    except ImportError as exc:
        pytest.skip(f"no generated trajectory_tracking.msg ({exc}): run inside ./rosenv after make workspace")
    from io import BytesIO

    buf = BytesIO()
    fill(TrackingStatus(), {**STATUS, "clock_offset_s": None}).serialize(buf)
    got = TrackingStatus()
    got.deserialize(buf.getvalue())
    back = to_status(got)
    assert back["e_norm"] == STATUS["e_norm"] and back["clock_offset_s"] is None and back["pull_ins"] == 3
    md5 = bagio._serde().typestore.generate_msgdef(MSG_TYPE)[1]
    assert TrackingStatus._md5sum == md5  # rosbags' registration is the same message


@pytest.mark.ros
def test_the_planner_gets_the_estimators_sigma_from_the_typed_status() -> None:
    """executor status -> TrackingStatus on the wire -> the planner node's decode: the 1-σ, or none."""
    pytest.importorskip("rospy")
    try:
        from trajectory_tracking.msg import TrackingStatus

        from trajectory_tracking.nodes.planner import _sigma
        from trajectory_tracking.nodes.status_pub import decode_status
    except ImportError as exc:
        pytest.skip(f"no generated trajectory_tracking.msg ({exc}): run inside ./rosenv after make workspace")
    from io import BytesIO

    def wire(st: Dict[str, Any]) -> Dict[str, Any]:
        buf = BytesIO()
        fill(TrackingStatus(), st).serialize(buf)
        raw = SimpleNamespace(_connection_header={"type": TrackingStatus._type}, _buff=buf.getvalue())
        out = decode_status(raw)
        assert out is not None
        return out

    got = wire(STATUS)
    assert _sigma(got) == (4e-4, 3e-4, 0.006) and got["estimate_cov_xy_m2"] == -2e-8
    assert got["estimator"] == "ekf:use_yaw=1" and got["estimator_fused"] == 350
    got = wire({"state": "running", "estimator": "orientation", "estimator_running": True})
    assert _sigma(got) is None and got["estimator"] == "orientation"


@pytest.mark.ros
def test_the_planner_gets_the_tube_from_the_typed_status() -> None:
    """The sweep's tube on the wire: (p, U_p) for the planner, or none (0 on the wire, never NaN)."""
    pytest.importorskip("rospy")
    try:
        from trajectory_tracking.msg import TrackingStatus

        from trajectory_tracking.nodes.planner import _tube
        from trajectory_tracking.nodes.status_pub import decode_status
    except ImportError as exc:
        pytest.skip(f"no generated trajectory_tracking.msg ({exc}): run inside ./rosenv after make workspace")
    from io import BytesIO

    no_tube = {"state": "running", "tube_m": None, "has_tube": False}
    for st, want in ((STATUS, (0.99, 0.031)), (no_tube, None)):
        buf = BytesIO()
        msg = fill(TrackingStatus(), st)
        assert msg.has_tube is (want is not None) and math.isfinite(msg.tube_m)
        msg.serialize(buf)
        raw = SimpleNamespace(_connection_header={"type": TrackingStatus._type}, _buff=buf.getvalue())
        got = decode_status(raw)
        assert got is not None and _tube(got) == want


def _echo_p(path: Path, names: Optional[List[str]] = None) -> List[Dict[str, str]]:
    """``rostopic echo -p -b PATH /executor/status`` as rows (column -> cell); checks the header.

    ``names``: the message's fields in the bag (default :data:`FIELDS`' names; a bag recorded with
    an older ``TrackingStatus`` carries its own definition).
    """
    names = [f.name for f in FIELDS] if names is None else names
    exe = shutil.which("rostopic")
    if exe is None:
        pytest.skip("no rostopic here (run inside ./rosenv)")
    done = subprocess.run([exe, "echo", "-p", "-b", str(path), bagio.STATUS], capture_output=True,
                          text=True, timeout=ECHO_TIMEOUT_S, check=False)
    assert done.returncode == 0, done.stderr
    lines = [ln for ln in done.stdout.splitlines() if ln.strip()]
    header = lines[0].split(",")
    assert header == ["%time", "field.header.seq", "field.header.stamp", "field.header.frame_id"] + [
        f"field.{n}" for n in names]  # one column per field
    rows = [dict(zip(header, ln.split(","))) for ln in lines[1:]]
    assert all(len(r) == len(header) for r in rows)
    for r in rows:
        for f, n in zip(FIELDS, names):
            if f.kind != "string":
                float(r[f"field.{n}"])  # numeric: nan for "not available", bool as 0/1
    return rows


@pytest.mark.ros
def test_rostopic_echo_p_gives_one_numeric_column_per_field(tmp_path: Path) -> None:
    """``rostopic echo -p -b BAG /executor/status``: a column per field, numbers where numeric."""
    rows = _echo_p(_typed_bag(tmp_path / "echo.bag", [{"state": "waiting", "controller": "robust"}, STATUS]))
    assert float(rows[-1]["field.e_norm"]) == pytest.approx(0.012)
    assert math.isnan(float(rows[0]["field.bound"])) and rows[-1]["field.saturated"] == "1"


@pytest.mark.ros
def test_rostopic_echo_p_of_a_recorded_bag() -> None:
    """The same for a bag recorded by record.launch from sim.launch (test/bags/typed_status.bag).

    It was recorded before the ``controller`` field (its message has ``mode`` there) and the
    estimator's fields (from ``estimator`` on).
    """
    old = [f.name for f in FIELDS]
    old = old[:old.index("estimator")]
    rows = _echo_p(TYPED_BAG, [("mode" if n == "controller" else n) for n in old])
    running = [r for r in rows if r["field.state"] == "running"]
    assert len(running) > MIN_STATUSES
    for r in running:
        assert math.isfinite(float(r["field.e_norm"])) and math.isfinite(float(r["field.bound"]))


def test_a_recorded_typed_bag_reports_its_bound() -> None:
    """report reads the recorded typed status: the bound (3.8) in force holds for the measured error."""
    bag = report.load_bag(TYPED_BAG)
    assert bag.types[bagio.STATUS] == MSG_TYPE
    rep = report.analyse(bag)
    assert rep.series.t_status.size > MIN_STATUSES
    assert rep.metrics["bound_samples"] > MIN_STATUSES and rep.metrics["bound_violations"] == 0
    assert rep.metrics["epsilon_m"] == recorded_status(bag)[-1]["epsilon_m"]  # from status_json


@pytest.mark.parametrize("path", [TYPED_BAG, *OLD_BAGS], ids=lambda p: p.stem)
def test_status_plot_is_written_headless(path: Path, tmp_path: Path) -> None:
    """``report --plot-status``'s figure, for the typed and the old (JSON) status alike."""
    bag = report.load_bag(path)
    s = status_series(bag)
    assert s["t"][0] == 0.0 and int(np.sum(np.isfinite(s["e_norm"]))) > MIN_STATUSES
    finite = np.isfinite(s["bound"]) & np.isfinite(s["e_norm"])
    assert np.all(s["e_norm"][finite] <= s["bound"][finite] + BOUND_TOLERANCE_M)
    png = plot_status(bag, tmp_path / "f" / "status.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_cli_plot_status(tmp_path: Path) -> None:
    png = tmp_path / "status.png"
    assert report_cli.main([str(TYPED_BAG), "--out", str(tmp_path / "r"), "--no-figures", "--quiet",
                            "--plot-status", str(png)]) == 0
    assert png.stat().st_size > 0


@pytest.mark.ros
def test_a_reader_subscribed_with_anymsg_takes_both_formats() -> None:
    """The planner's ``decode_status``: the typed status and an old bag's JSON String alike."""
    pytest.importorskip("rospy")
    try:
        from trajectory_tracking.msg import TrackingStatus

        from trajectory_tracking.nodes.status_pub import decode_status
    except ImportError as exc:
        pytest.skip(f"no generated trajectory_tracking.msg ({exc}): run inside ./rosenv after make workspace")
    from io import BytesIO

    from std_msgs.msg import String

    def raw(msg: Any) -> SimpleNamespace:
        buf = BytesIO()
        msg.serialize(buf)
        return SimpleNamespace(_connection_header={"type": msg._type}, _buff=buf.getvalue())

    typed = decode_status(raw(fill(TrackingStatus(), STATUS)))
    old = decode_status(raw(String(data=json.dumps(STATUS))))
    assert typed is not None and old is not None
    for key in ("state", "t", "e_norm", "bound", "transmissions_used"):
        assert typed[key] == old[key] == STATUS[key], key
    assert decode_status(raw(String(data="not json"))) is None
    assert decode_status(SimpleNamespace(_connection_header={"type": "std_msgs/UInt32"}, _buff=b"")) is None


@pytest.mark.parametrize("path, controller", [(TYPED_BAG, "robust"), (OLD_BAGS[0], "robust"),
                                              (OLD_BAGS[1], "intermittent")],
                         ids=lambda p: getattr(p, "stem", p))
def test_an_old_bag_status_names_the_controller_its_mode_ran(path: Path, controller: str) -> None:
    """Bags recorded before ``controller`` (typed with ``mode``, or JSON with ``mode``): the reader
    gives each status the controller the mode ran (closed_loop -> robust), so report and replay
    ask the registry as for a new bag."""
    _, dicts = bagio.status_dicts(report.load_bag(path))
    assert dicts and {d.get("mode") for d in dicts} != {None}  # recorded with the former field
    assert {d["controller"] for d in dicts} == {controller}
    rep = report.analyse(report.load_bag(path))
    assert rep.metrics["controller"] == controller
    reason = rep.metrics["velocity_bound_violations"]["reason"]  # the triggered law (4.25), else (2.15)
    assert ("(4.25)" in reason) == (controller == "intermittent"), reason


def test_a_new_status_round_trips_its_controller() -> None:
    """The typed field is ``controller``; e_upper is the bound for a controller that triggers."""
    assert message_values({"controller": "intermittent", "bound": 0.1})["e_upper"] == 0.1
    assert math.isnan(message_values({"controller": "robust", "bound": 0.1})["e_upper"])
    back = to_status(SimpleNamespace(**message_values({"controller": "kanayama"})))
    assert back["controller"] == "kanayama"
