"""trajectory_tracking.entry: a missing Python dependency is ONE line naming it and its install
command, exit status 1 (simulated with a sys.meta_path finder that refuses the module)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from trajectory_tracking import entry

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = sorted(p for p in (ROOT / "scripts").iterdir() if p.is_file())


class _Refuse:
    """A meta path finder for which the given top-level modules do not exist."""

    def __init__(self, *names: str) -> None:
        self.names = set(names)

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in self.names:
            raise ModuleNotFoundError(f"No module named '{name}'", name=name)
        return None


@pytest.fixture
def refuse(monkeypatch):
    """refuse("numpy"): numpy cannot be imported in this test (sys.modules entries hidden too)."""

    def _apply(*names: str) -> None:
        for mod in list(sys.modules):
            if mod.split(".")[0] in names:
                monkeypatch.delitem(sys.modules, mod)
        monkeypatch.setattr(sys, "meta_path", [_Refuse(*names), *sys.meta_path])

    return _apply


@pytest.fixture
def fake_module(tmp_path, monkeypatch):
    """fake_module(NAME, BODY): an importable module NAME with the source BODY."""

    def _make(name: str, body: str) -> str:
        (tmp_path / f"{name}.py").write_text(textwrap.dedent(body), encoding="utf-8")
        monkeypatch.syspath_prepend(str(tmp_path))
        monkeypatch.delitem(sys.modules, name, raising=False)
        return name

    return _make


def _one_line(text: str) -> str:
    lines = text.splitlines()
    assert len(lines) == 1, f"expected one line, got {lines!r}"
    return lines[0]


@pytest.mark.parametrize("module,install", [
    ("numpy", "apt-get install python3-numpy"),
    ("matplotlib", "apt-get install python3-matplotlib"),
    ("rosbags", "pip install"),
    ("yaml", "apt-get install python3-yaml"),
    ("rospy", "python3-rospy"),
])
def test_missing_at_import_is_one_line_with_the_install_command(refuse, fake_module, module, install):
    name = fake_module(f"tt_fake_node_{module}", f"import {module}\n\ndef main():\n    return 0\n")
    refuse(module)
    err = io.StringIO()
    status = entry.run(name, argv=["executor"], stderr=err)
    assert status == 1
    line = _one_line(err.getvalue())
    assert line.startswith("executor: missing Python package")
    assert f"'{module}'" in line and install in line


def test_missing_inside_main_is_caught_too(refuse, fake_module):
    name = fake_module("tt_fake_lazy", "def main():\n    import matplotlib.pyplot\n    return 0\n")
    refuse("matplotlib")
    err = io.StringIO()
    assert entry.run(name, argv=["report"], stderr=err) == 1
    assert "python3-matplotlib" in _one_line(err.getvalue())


def test_unknown_module_is_one_line_without_a_guess(refuse, fake_module):
    name = fake_module("tt_fake_unknown", "import tt_no_such_thing\n\ndef main():\n    return 0\n")
    err = io.StringIO()
    assert entry.run(name, argv=["link"], stderr=err) == 1
    line = _one_line(err.getvalue())
    assert "tt_no_such_thing" in line and "no known dependency" in line


@pytest.mark.parametrize("returned,status", [(None, 0), (0, 0), (3, 3)])
def test_main_status_passes_through(fake_module, returned, status):
    name = fake_module(f"tt_fake_ok_{status}_{returned}", f"def main():\n    return {returned!r}\n")
    assert entry.run(name, argv=["x"], stderr=io.StringIO()) == status


def test_needs_reexecs_under_the_repository_venv_once(tmp_path, refuse, monkeypatch):
    (tmp_path / "scripts").mkdir()
    script = tmp_path / "scripts" / "planner"
    script.write_text("")
    venv_py = tmp_path / ".venv" / "bin" / "python"
    venv_py.parent.mkdir(parents=True)
    venv_py.write_text("")
    refuse("pygame")
    monkeypatch.delenv("TRAJECTORY_TRACKING_REEXEC", raising=False)
    calls = []
    entry.run("json", "dumps", needs=("pygame",), argv=[str(script), "--load", "a.csv"],
              stderr=io.StringIO(), execv=lambda py, args: calls.append((py, args)))
    assert calls == [(str(venv_py), [str(venv_py), str(script.resolve()), "--load", "a.csv"])]
    assert os.environ.get("TRAJECTORY_TRACKING_REEXEC") == "1"
    # the re-run program (guard set) does not loop: it reports the package instead
    err = io.StringIO()
    assert entry.run("json", "dumps", needs=("pygame",), argv=[str(script)], stderr=err,
                     execv=lambda py, args: calls.append((py, args))) == 1
    assert len(calls) == 1 and "python3-pygame" in _one_line(err.getvalue())


def test_every_script_goes_through_entry_run():
    for script in SCRIPTS:
        text = script.read_text(encoding="utf-8")
        assert "from trajectory_tracking.entry import run" in text and "sys.exit(run(" in text, script.name
        assert len(text.splitlines()) <= 16, f"{script.name}: scripts stay a few lines"


@pytest.mark.parametrize("script,args", [("report", ["--help"]), ("simulate", ["--help"])])
def test_real_script_without_numpy_exits_1_with_one_line(script, args):
    """The real script and module chain, in a child Python where numpy does not exist."""
    code = textwrap.dedent(f"""
        import runpy, sys
        class Refuse:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] == "numpy":
                    raise ModuleNotFoundError("No module named 'numpy'", name="numpy")
        sys.meta_path.insert(0, Refuse())
        sys.argv = [{str(ROOT / "scripts" / script)!r}, *{args!r}]
        runpy.run_path(sys.argv[0], run_name="__main__")
    """)
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    got = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert got.returncode == 1, got.stderr
    line = _one_line(got.stderr)
    assert line.startswith(f"{script}: missing Python package 'numpy'") and "python3-numpy" in line
