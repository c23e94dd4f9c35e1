"""Trajectory format, validation, interpolation, resampling, resolve and the thesis importer."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from trajectory_tracking.errors import ParameterError, TrajectoryError
from trajectory_tracking.trajectory import (
    Trajectory,
    arc_length_resample,
    format_csv,
    import_thesis_csv,
    load,
    load_csv,
    resolve,
    save_csv,
    shipped_names,
)

REPO = Path(__file__).resolve().parents[2]


def thesis_file(name: str) -> Path:
    """A file of the thesis' data (folder in $TT_THESIS_DATA, not shipped), or skip the test."""
    env = os.environ.get("TT_THESIS_DATA")
    if not env:
        pytest.skip("thesis data not configured: set TT_THESIS_DATA to the folder of the thesis' data")
    p = Path(env) / name
    if not p.is_file():
        pytest.skip(f"thesis data not available: {p} (TT_THESIS_DATA = {env})")
    return p


def write(tmp_path: Path, text: str, name: str = "traj.csv") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def simple() -> Trajectory:
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    xy = np.column_stack([t, t ** 2])
    return Trajectory.from_arrays(t, xy, source="simple")


# ---------------------------------------------------------------- round trip


def test_save_load_round_trip(tmp_path):
    tr = Trajectory.from_arrays([0.0, 0.1, 0.3], [[0, 0], [0.123456, -1.5], [2.0, 3.0]],
                                comments=["made by a test"])
    p = tmp_path / "rt.csv"
    tr.save_csv(p)
    back = load_csv(p)
    assert back.source == str(p)
    assert back.comments == ("made by a test",)
    np.testing.assert_allclose(back.t, tr.t, atol=1e-9)
    np.testing.assert_allclose(back.xy, tr.xy, atol=1e-9)
    assert np.array_equal(back.segment, [0, 0, 0])
    # deterministic text: a second save gives the same bytes
    p2 = tmp_path / "rt2.csv"
    save_csv(p2, back)
    assert p.read_text() == p2.read_text()
    assert p.read_text().splitlines()[1] == "t,x,y"


def test_round_trip_with_segments(tmp_path):
    tr = Trajectory.from_arrays([0, 1, 2, 5, 6], [[0, 0], [1, 0], [2, 0], [2, 0], [2, 1]], [0, 0, 0, 1, 1])
    p = tmp_path / "seg.csv"
    tr.save_csv(p)
    assert "t,x,y,segment" in p.read_text()
    back = load_csv(p)
    assert np.array_equal(back.segment, [0, 0, 0, 1, 1])
    assert back.n_segments == 2


def test_no_negative_zero_in_output():
    tr = Trajectory.from_arrays([0, 1], [[-1e-12, -0.0], [1, 1]])
    assert "-0.0" not in format_csv(tr)


def test_comments_and_blank_lines_and_crlf(tmp_path):
    p = write(tmp_path, "# source: test\r\n#\r\nt, x, y\r\n0,0,0\r\n\r\n1,1,0\r\n")
    tr = load_csv(p)
    assert len(tr) == 2
    assert tr.comments[0] == "source: test"


# ---------------------------------------------------------------- malformed files

MALFORMED = {
    "empty": ("", 1, "empty"),
    "only_comments": ("# nothing\n", 1, "header"),
    "no_header": ("0,0,0\n1,1,1\n", 1, "missing header"),
    "bad_header": ("time,x,y\n0,0,0\n1,1,1\n", 1, "header must be"),
    "header_only": ("t,x,y\n", 1, "at least two samples"),
    "wrong_columns": ("t,x,y\n0,0,0\n1,1\n", 3, "expected 3 columns"),
    "too_many_columns": ("t,x,y\n0,0,0\n1,1,1,1\n", 3, "expected 3 columns"),
    "nan": ("t,x,y\n0,0,0\n1,nan,1\n", 3, "finite"),
    "inf": ("#c\nt,x,y\n0,0,0\n1,1,inf\n", 4, "finite"),
    "abc": ("t,x,y\n0,0,0\n1,abc,1\n", 3, "'abc' is not a number"),
    "empty_field": ("t,x,y\n0,0,0\n1,,1\n", 3, "is not a number"),
    "one_sample": ("# one\nt,x,y\n0,0,0\n", 3, "at least two samples"),
    "equal_t": ("t,x,y\n0,0,0\n0.5,1,1\n0.5,2,2\n", 4, "strictly increasing"),
    "decreasing_t": ("t,x,y\n0,0,0\n0.36,1,1\n0.34,2,2\n", 4, "0.34 after 0.36"),
    "decreasing_segment": ("t,x,y,segment\n0,0,0,0\n1,1,1,1\n2,2,2,1\n3,3,3,0\n", 5, "non-decreasing"),
    "fractional_segment": ("t,x,y,segment\n0,0,0,0\n1,1,1,0.5\n", 3, "integer"),
    "short_segment": ("t,x,y,segment\n0,0,0,0\n1,1,1,0\n2,2,2,1\n", 4, "only one sample"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_file_names_file_and_line(tmp_path, case):
    text, line, words = MALFORMED[case]
    p = write(tmp_path, text, name=f"{case}.csv")
    with pytest.raises(TrajectoryError) as info:
        load_csv(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}:{line}:"), msg
    assert f"{case}.csv" in msg
    assert words in msg, msg


def test_strictly_increasing_message_format(tmp_path):
    p = write(tmp_path, "t,x,y\n0.30,0,0\n0.36,1,1\n0.34,2,2\n", name="circle.csv")
    msg = r"circle\.csv:4: t must be strictly increasing \(0\.34 after 0\.36\)"
    with pytest.raises(TrajectoryError, match=msg):
        load_csv(p)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(TrajectoryError, match="no such file"):
        load_csv(tmp_path / "nope.csv")
    with pytest.raises(TrajectoryError, match="directory"):
        load_csv(tmp_path)


def test_binary_file(tmp_path):
    p = tmp_path / "bin.csv"
    p.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(TrajectoryError, match=r"bin\.csv"):
        load_csv(p)


@pytest.mark.parametrize("t,xy,words", [
    ([0.0], [[0, 0]], "at least two"),
    ([0.0, 0.0], [[0, 0], [1, 1]], "strictly increasing"),
    ([0.0, 1.0], [[0, 0], [np.nan, 1]], "finite"),
    ([0.0, 1.0], [[0, 0, 0], [1, 1, 1]], "shape"),
    ([0.0, 1.0, 2.0], [[0, 0], [1, 1]], "shape"),
    ([[0.0, 1.0]], [[0, 0], [1, 1]], "shape"),
    (["a", "b"], [[0, 0], [1, 1]], "numeric"),
])
def test_from_arrays_validation_names_source(t, xy, words):
    with pytest.raises(TrajectoryError) as info:
        Trajectory.from_arrays(t, xy, source="planner path")
    assert str(info.value).startswith("planner path"), str(info.value)
    assert words in str(info.value)


def test_from_arrays_segment_validation():
    with pytest.raises(TrajectoryError, match="src: sample 2: segment must be non-decreasing"):
        Trajectory.from_arrays([0, 1, 2, 3], [[0, 0]] * 4, [1, 1, 0, 0], source="src")
    with pytest.raises(TrajectoryError, match="integer"):
        Trajectory.from_arrays([0, 1], [[0, 0]] * 2, [0, 0.5], source="src")


def test_arrays_are_read_only():
    tr = simple()
    with pytest.raises(ValueError):
        tr.t[0] = 5.0
    with pytest.raises(ValueError):
        tr.velocity()[0, 0] = 5.0


# ---------------------------------------------------------------- velocity and interpolation


def test_velocity_forward_difference_last_zero():
    tr = simple()
    v = tr.velocity()
    np.testing.assert_allclose(v[:-1, 0], 1.0)
    np.testing.assert_allclose(v[:-1, 1], np.diff(tr.xy[:, 1]) / 0.5)
    assert np.all(v[-1] == 0)
    np.testing.assert_allclose(tr.speed(), np.linalg.norm(v, axis=1))
    assert tr.speed_max == pytest.approx(math.hypot(1, 3.5))
    assert tr.duration == 2.0
    assert tr.w_r_max(0.5) == pytest.approx(tr.speed_max / 0.5)
    with pytest.raises(ParameterError):
        tr.w_r_max(0.0)


def test_sample_interpolates_and_clamps():
    tr = simple()
    q = np.array([-1.0, 0.0, 0.25, 0.5, 1.75, 2.0, 9.0])
    z = tr.sample(q)
    assert z.shape == (7, 2)
    np.testing.assert_allclose(z[:, 0], [0, 0, 0.25, 0.5, 1.75, 2.0, 2.0])
    np.testing.assert_allclose(z[2, 1], 0.125)  # halfway between 0 and 0.25
    np.testing.assert_allclose(tr.sample(tr.t), tr.xy)
    assert tr.sample(0.25).shape == (2,)
    assert tr.sample(np.zeros((3, 4))).shape == (3, 4, 2)
    with pytest.raises(ParameterError):
        tr.sample(np.nan)


def test_velocity_at_piecewise_constant():
    tr = simple()
    v = tr.velocity()
    q = np.array([-0.1, 0.0, 0.49, 0.5, 1.99, 2.0, 3.0])
    va = tr.velocity_at(q)
    np.testing.assert_allclose(va, [[0, 0], v[0], v[0], v[1], v[3], [0, 0], [0, 0]])
    # consistent with sample(): the position advances by velocity_at * dt inside an interval
    t0, dt = 0.6, 0.3
    np.testing.assert_allclose(tr.sample(t0 + dt) - tr.sample(t0), tr.velocity_at(t0) * dt)


def test_segments_stop_and_parts():
    t = [0, 1, 2, 5, 6, 7]
    xy = [[0, 0], [1, 0], [2, 0], [2, 0], [2, 1], [2, 2]]
    tr = Trajectory.from_arrays(t, xy, [0, 0, 0, 1, 1, 1], source="street")
    v = tr.velocity()
    assert np.all(v[2] == 0)  # last sample of segment 0: the robot stops
    np.testing.assert_allclose(v[3], [0, 1])
    np.testing.assert_allclose(tr.sample(3.5), [2, 0])  # holds during the stop
    np.testing.assert_allclose(tr.velocity_at(3.5), [0, 0])
    parts = tr.segments()
    assert [len(p) for p in parts] == [3, 3]
    assert parts[1].t[0] == 5.0  # global time axis
    assert parts[1].shifted_to(0.0).t[0] == 0.0
    assert tr.segment_at(np.array([0.5, 3.0, 5.5])).tolist() == [0, 0, 1]
    assert tr.length == pytest.approx(4.0)
    assert simple().segments()[0] is not None and len(simple().segments()) == 1


def test_segment_jump_holds_then_jumps():
    tr = Trajectory.from_arrays([0, 1, 3, 4], [[0, 0], [1, 0], [5, 5], [6, 5]], [0, 0, 1, 1])
    np.testing.assert_allclose(tr.sample(2.0), [1, 0])
    np.testing.assert_allclose(tr.sample(3.0), [5, 5])


def test_heading_rate_on_circle():
    th = np.arange(0, 2 * np.pi, 0.01)
    tr = Trajectory.from_arrays(th / 2.0, np.column_stack([np.cos(th), np.sin(th)]))  # 2 rad/s
    rate = tr.heading_rate()
    np.testing.assert_allclose(rate[:-2], 2.0, rtol=1e-6)
    assert rate[-1] == 0.0


# ---------------------------------------------------------------- transformations


def test_resample_uniform():
    tr = simple()
    r = tr.resample(0.3)
    np.testing.assert_allclose(np.diff(r.t), 0.3)
    assert r.t[-1] <= tr.t[-1] and r.t[-1] > tr.t[-1] - 0.3
    np.testing.assert_allclose(r.xy, tr.sample(r.t))
    exact = tr.resample(0.25)
    assert exact.t[-1] == pytest.approx(2.0)
    with pytest.raises(ParameterError):
        tr.resample(0.0)
    with pytest.raises(ParameterError):
        tr.resample(5.0)


def test_time_scaled_and_with_speed():
    tr = simple()
    slow = tr.time_scaled(2.0)
    assert slow.duration == pytest.approx(4.0)
    assert slow.speed_max == pytest.approx(tr.speed_max / 2)
    fixed = tr.with_speed(0.07)
    assert fixed.speed_max == pytest.approx(0.07)
    np.testing.assert_allclose(fixed.xy, tr.xy)
    with pytest.raises(ParameterError):
        tr.time_scaled(-1.0)
    with pytest.raises(ParameterError):
        tr.with_speed(0.0)


@pytest.mark.parametrize("speed,ds", [(0.07, 0.0014), (1.0, 0.02), (0.2, 0.01)])
def test_arc_length_resample_spacing(speed, ds):
    u = np.linspace(0, 2 * np.pi, 2000)
    pts = np.column_stack([0.5 * np.cos(u), 0.5 * np.sin(u)])  # smooth drawn curve
    pts = np.vstack([pts[:10], pts[9:10], pts[10:]])  # a repeated point is dropped
    tr = arc_length_resample(pts, speed, ds)
    step = np.linalg.norm(np.diff(tr.xy, axis=0), axis=1)
    np.testing.assert_allclose(step[:-1], ds, rtol=1e-4)
    assert step[-1] <= ds + 1e-12
    np.testing.assert_allclose(np.diff(tr.t)[:-1], ds / speed, rtol=1e-9)
    assert tr.speed_max == pytest.approx(speed, rel=1e-4)
    assert tr.speed_max <= speed + 1e-9
    np.testing.assert_allclose(tr.xy[0], pts[0])
    np.testing.assert_allclose(tr.xy[-1], pts[-1], atol=1e-12)


def test_arc_length_resample_straight_exact():
    tr = arc_length_resample([[0, 0], [1, 0]], 0.1, 0.25)
    np.testing.assert_allclose(tr.t, [0, 2.5, 5, 7.5, 10])
    np.testing.assert_allclose(tr.xy[:, 0], [0, 0.25, 0.5, 0.75, 1.0])


@pytest.mark.parametrize("pts", [[], [[1, 1]], [[1, 1], [1, 1], [1, 1]]])
def test_arc_length_resample_rejects_degenerate(pts):
    with pytest.raises(TrajectoryError, match="at least two distinct points"):
        arc_length_resample(pts, 0.1, 0.01, source="drawing")


def test_arc_length_resample_rejects_bad_params():
    with pytest.raises(ParameterError, match="speed_mps"):
        arc_length_resample([[0, 0], [1, 0]], 0.0, 0.01)
    with pytest.raises(ParameterError, match="ds_m"):
        arc_length_resample([[0, 0], [1, 0]], 0.1, -1)
    with pytest.raises(TrajectoryError, match="finite"):
        arc_length_resample([[0, 0], [np.inf, 0]], 0.1, 0.01)


# ---------------------------------------------------------------- resolve


def test_resolve_shipped_names():
    names = shipped_names()
    assert "circle" in names and "circle_tb3" in names
    p = resolve("circle")
    assert p.name == "circle.csv" and p.parent == REPO / "trajectories"
    assert resolve("circle_tb3.csv").name == "circle_tb3.csv"
    assert len(load("circle")) == 316
    assert len(Trajectory.load("circle_tb3")) > 2


def test_resolve_path_and_unknown(tmp_path):
    p = write(tmp_path, "t,x,y\n0,0,0\n1,1,1\n")
    assert resolve(p) == p
    assert resolve(str(p)) == p
    with pytest.raises(TrajectoryError) as info:
        resolve("no_such_trajectory")
    assert "shipped:" in str(info.value) and "circle_tb3" in str(info.value)
    with pytest.raises(TrajectoryError, match="no such file"):
        resolve(tmp_path / "missing.csv")


# ---------------------------------------------------------------- thesis importer


def test_import_thesis_layout_synthetic(tmp_path):
    p = write(tmp_path, "1,2,3\n4,5,6\n0,0,0\n", "synth.csv")
    tr = import_thesis_csv(p, 0.5, scale=2.0, offset=(1.0, -1.0))
    np.testing.assert_allclose(tr.t, [0, 0.5, 1.0])
    np.testing.assert_allclose(tr.xy, [[3, 7], [5, 9], [7, 11]])
    tr2 = import_thesis_csv(p, 0.1, scale=(1.0, 10.0), rows=(2, 0))
    np.testing.assert_allclose(tr2.xy, [[0, 10], [0, 20], [0, 30]])
    assert "synth.csv" in tr.comments[0]


def test_import_thesis_errors(tmp_path):
    p = write(tmp_path, "1,2,3\n4,x,6\n", "bad.csv")
    with pytest.raises(TrajectoryError, match=r"bad\.csv:2: column 2: 'x' is not a number"):
        import_thesis_csv(p, 0.1)
    q = write(tmp_path, "1,2,3\n4,5\n", "ragged.csv")
    with pytest.raises(TrajectoryError, match=r"ragged\.csv:2:"):
        import_thesis_csv(q, 0.1)
    with pytest.raises(TrajectoryError, match="need row 2"):
        import_thesis_csv(q, 0.1, rows=(0, 2))
    one = write(tmp_path, "1\n2\n", "one.csv")
    with pytest.raises(TrajectoryError, match="at least two"):
        import_thesis_csv(one, 0.1)
    with pytest.raises(ParameterError, match="h"):
        import_thesis_csv(p, 0.0)
    with pytest.raises(TrajectoryError, match="no such file"):
        import_thesis_csv(tmp_path / "none.csv", 0.1)


@pytest.mark.thesis_data
def test_thesis_circle_import():
    tr = import_thesis_csv(thesis_file("circle.csv"), 0.02)
    assert len(tr) == 316
    np.testing.assert_allclose(tr.xy[0], [1.0, 1.0], atol=1e-9)
    v = tr.speed()[:-1]
    np.testing.assert_allclose(v, 1.0, atol=1e-3)
    assert tr.duration == pytest.approx(6.3)
    # least-squares circle fit: centre (0, 1), radius 1 (the thesis' points drift ~1 cm: Euler-built)
    x, y = tr.xy.T
    a = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    cx, cy, c = np.linalg.lstsq(a, x ** 2 + y ** 2, rcond=None)[0]
    r = math.sqrt(c + cx ** 2 + cy ** 2)
    assert abs(cx) < 0.02 and abs(cy - 1.0) < 0.02 and abs(r - 1.0) < 0.02
    # counter-clockwise
    assert tr.xy[1, 1] > tr.xy[0, 1]


@pytest.mark.thesis_data
def test_thesis_lane_change_and_city_street_import():
    lc = import_thesis_csv(thesis_file("lane_change.csv"), 0.08)
    assert len(lc) == 106
    assert lc.speed_max == pytest.approx(6.0, rel=1e-3)
    p1 = thesis_file("pt1.csv")
    # inches -> metres and the 2.31 x 1.80 m arena (as given with the thesis' data)
    sx, sy = 0.0254 * 2.3114 / 2.3368, 0.0254 * 1.8034 / 1.8288
    ox, oy = -(0.3048 + 0.03175) * 2.3114 / 2.3368, -0.3175 * 1.8034 / 1.8288 - 1.8034 / 2
    st = import_thesis_csv(p1, 0.1, scale=(sx, sy), offset=(ox, oy))
    assert np.all(np.abs(st.xy[:, 0]) < 2.4) and np.all(np.abs(st.xy[:, 1]) < 1.9)


@pytest.mark.thesis_data
def test_thesis_import_cli_round_trip(tmp_path):
    from trajectory_tracking.cli.trajectories import main_import

    out = tmp_path / "circle_imported.csv"
    assert main_import([str(thesis_file("circle.csv")), str(out), "--h", "0.02"]) == 0
    tr = load_csv(out)
    assert len(tr) == 316
    assert tr.comments and "circle.csv" in tr.comments[0]


def test_import_cli_synthetic_and_errors(tmp_path, capsys):
    from trajectory_tracking.cli.trajectories import main_import

    src = write(tmp_path, "10,20,30\n1,2,3\n", "in.csv")
    out = tmp_path / "out.csv"
    assert main_import([str(src), str(out), "--h", "0.5", "--scale", "0.1,2", "--offset=-1,1"]) == 0
    tr = load_csv(out)
    np.testing.assert_allclose(tr.xy, [[0, 3], [1, 5], [2, 7]])
    np.testing.assert_allclose(tr.t, [0, 0.5, 1.0])
    capsys.readouterr()
    assert main_import([str(tmp_path / "missing.csv"), str(out), "--h", "0.5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "missing.csv: no such file" in err and "Traceback" not in err
    assert main_import([str(src), str(out), "--h", "-1"]) == 2
    assert "error: h:" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main_import([str(src), str(out), "--h", "0.5", "--offset", "abc"])
    assert info.value.code == 2


def test_shifted_to_rejects_non_finite_start() -> None:
    traj = Trajectory.from_arrays([0.0, 1.0], [[0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(ParameterError, match="t0"):
        traj.shifted_to(math.nan)
