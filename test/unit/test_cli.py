"""The ``simulate`` and ``experiments`` command-line interfaces (in-process, and one subprocess)."""

from __future__ import annotations

import csv
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from trajectory_tracking.cli import experiments as cli_experiments
from trajectory_tracking.cli import simulate as cli_simulate
from trajectory_tracking.progress import Progress

ROOT = Path(__file__).resolve().parents[2]


def run(capsys, *argv):
    rc = cli_simulate.main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture()
def bad_csv(tmp_path):
    p = tmp_path / "broken.csv"
    p.write_text("t,x,y\n0,0,0\n0.1,abc,0\n", encoding="utf-8")
    return p


@pytest.mark.parametrize("argv,needle", [
    (["--l", "0"], "l"),
    (["--l", "-1"], "l"),
    (["--k", "0"], "k"),
    (["--k", "-2"], "k"),
    (["--controller", "intermittent", "--p", "1", "--noise-v", "0.1", "--noise-w", "0.1"], "p"),
    (["--controller", "intermittent", "--p", "-0.5", "--noise-v", "0.1", "--noise-w", "0.1"], "p"),
    (["--controller", "intermittent", "--epsilon", "0", "--noise-v", "0.1", "--noise-w", "0.1"], "epsilon"),
    (["--controller", "intermittent", "--epsilon", "-1", "--noise-v", "0.1", "--noise-w", "0.1"], "epsilon"),
    (["--trajectory", "no_such_trajectory"], "no_such_trajectory"),
    (["--trajectory", "/nonexistent/dir/file.csv"], "no such file"),
    (["--start", "1,2"], "--start"),
    (["--controller", "magic"], "--controller"),
    (["--noise-v", "-1"], "--noise-v"),
    (["--trials", "0"], "--trials"),
    (["--k", "abc"], "--k"),
])
def test_bad_inputs_exit_2_with_a_message(capsys, argv, needle):
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    assert err.startswith("error: ") and needle in err
    assert "Traceback" not in err and out == ""


def test_malformed_file_names_file_and_line(capsys, bad_csv):
    rc, _, err = run(capsys, "--trajectory", str(bad_csv))
    assert rc == 2
    assert err.startswith("error: ") and "broken.csv" in err and ":3" in err


def _table_row(out, label="all"):
    lines = out.splitlines()
    i = next(n for n, line in enumerate(lines) if line.lstrip().startswith("group"))
    head = lines[i]
    row = next(line for line in lines[i + 2:] if line.split()[0] == label)
    # columns are right-aligned under their headers
    ends = [m.end() for m in re.finditer(r"\S+(?: \S+)*", head)]
    starts = [0] + [e + 2 for e in ends[:-1]]
    names = [head[a:b].strip() for a, b in zip(starts, ends)]
    return {nm: row[a:b].strip() for nm, a, b in zip(names, starts, ends)}


def test_summary_table(capsys):
    rc, out, err = run(capsys, "--trajectory", "circle", "--k", "1.3", "--m", "0.3", "--start", "1.6,1,0.785")
    assert rc == 0, err
    for word in ("RMS e", "max e", "final e", "max|v|", "v bound", "v_max", "max|w|", "e violations",
                 "v,w violations", "triggers", "(2.10)", "(2.18)"):
        assert word in out


def test_summary_exact_solution_reports_the_deviation(capsys):
    """Experiment 1 Case 2: (2.10) is exact, not an upper bound: a deviation, no violations."""
    rc, out, err = run(capsys, "--trajectory", "circle", "--k", "1.3", "--m", "0.3", "--l", "0.3",
                       "--start", "1.6,1,0.785398")
    assert rc == 0, err
    assert "not an upper bound" in out and "89" not in out
    row = _table_row(out)
    assert row["e bound"] == "(2.10) exact" and row["e violations"] == "-"
    assert float(row["|e-(2.10)|"]) == pytest.approx(0.0041, abs=1e-4)  # measured 4.1 mm
    assert float(row["per h"]) == pytest.approx(0.21, abs=0.01)  # 0.0041 m / 0.02 s
    assert row["v,w violations"] == "0"


def test_summary_upper_bound_states_the_allowance(capsys):
    """Experiment 4 level 1: (3.8) is 0 and Euler's 1.5 mm cross it, within the allowance."""
    rc, out, err = run(capsys, "--trajectory", "lane_change", "--controller", "robust", "--l", "2",
                       "--k", "2", "--m", "5", "--trials", "3")
    assert rc == 0, err
    header = out.split("\ngroup")[0]
    assert "violations" in header and "beyond the Euler discretisation allowance of 0.0078" in header
    row = _table_row(out)
    assert row["e bound"] == "(3.8)"
    assert row["e violations"].startswith("0 (") and "within" in row["e violations"]
    assert "|e-(2.10)|" not in out


@pytest.mark.parametrize("controller,extra", [
    ("open_loop", []),
    ("continuous", []),
    ("robust", ["--noise-v", "0.1", "--noise-w", "0.5", "--noise-relative-to", "command", "--delay", "0.08"]),
    ("intermittent", ["--dt", "0.01", "--noise-v", "0.1", "--noise-w", "0.1",
                      "--noise-relative-to", "reference"]),
])
def test_out_csv_columns(capsys, tmp_path, controller, extra):
    out_csv = tmp_path / "run.csv"
    rc, _, err = run(capsys, "--trajectory", "circle", "--controller", controller, "--trials", "2",
                     "--start", "1.6,1,0.785", "--out", str(out_csv), *extra)
    assert rc == 0, err
    with open(out_csv, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == cli_simulate.CSV_COLUMNS
    assert rows[0] == ["trial", "t", "x_b", "y_b", "theta", "v", "w", "e_norm", "bound", "trigger",
                       "allowance"]
    body = rows[1:]
    assert {r[0] for r in body} == {"0", "1"}
    assert {r[9] for r in body} <= {"0", "1"}
    bounds = [r[8] for r in body]
    allowances = [r[10] for r in body]
    if controller == "open_loop":
        assert all(b == "" for b in bounds)  # no guarantee: empty, never NaN
    else:
        assert all(b != "" for b in bounds)
    if controller in ("open_loop", "continuous"):  # no bound / the exact (2.10): no allowance
        assert all(a == "" for a in allowances)
    else:
        assert all(a != "" and float(a) >= 0 for a in allowances)
    assert not any("nan" in c.lower() for r in body for c in r)
    if controller == "intermittent":
        assert any(r[9] == "1" for r in body)


def test_plot_writes_png(capsys, tmp_path):
    png = tmp_path / "run.png"
    rc, _, err = run(capsys, "--trajectory", "lane_change", "--controller", "robust", "--l", "2", "--k", "2",
                     "--m", "5", "--noise-v", "0.1", "--noise-w", "0.5", "--noise-relative-to", "command",
                     "--delay-steps", "4", "--trials", "20", "--plot", str(png))
    assert rc == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_tb3_defaults(capsys):
    rc, out, _ = run(capsys, "--trajectory", "circle_tb3")
    assert rc == 0
    assert "l = 0.0476 m" in out and "0.22" in out and "2.84" in out


def test_script_runs_without_ros(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS")}
    env.pop("PYTHONPATH", None)
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "simulate"), "--l", "0"],
                          capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: l") and "Traceback" not in proc.stderr


def test_experiments_cli_bad_inputs(capsys, tmp_path):
    assert cli_experiments.main(["5", "--out", str(tmp_path)]) == 2
    assert "error: " in capsys.readouterr().err
    assert cli_experiments.main(["1"]) == 2  # --out missing
    assert "--out" in capsys.readouterr().err
    assert cli_experiments.main(["2", "--out", str(tmp_path), "--logo", str(tmp_path / "none.csv")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_delay_only_for_the_robust_controller(capsys):
    rc, _, err = run(capsys, "--controller", "continuous", "--delay-steps", "4")
    assert rc == 2 and err.startswith("error: --delay")


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_silent_unless_tty():
    quiet_stream = io.StringIO()
    with Progress(10, "x", stream=quiet_stream) as bar:
        for _ in range(10):
            bar.update()
    assert quiet_stream.getvalue() == ""  # not a terminal
    tty = _Tty()
    with Progress(10, "mc", quiet=True, stream=tty) as bar:
        bar.update(10)
    assert tty.getvalue() == ""  # --quiet
    tty = _Tty()
    with Progress(4, "mc", stream=tty) as bar:
        for _ in range(4):
            bar.update()
    text = tty.getvalue()
    assert "mc [" in text and "4/4" in text and text.endswith("\n")
