"""tools/check_installs.py's scanners and dependency closure (pure parts: no dpkg, no apt)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data"
"""Sample sources for the scanners (text files, so that they are not taken for this project's own calls)."""
sys.path.insert(0, str(ROOT / "tools"))
import check_installs as ci  # noqa: E402


def _programs(uses):
    return [u.name for u in uses if u.kind == "program"]


def test_python_scan_finds_subprocess_lists_which_and_which_helpers():
    src = (DATA / "scan_sample_py.txt").read_text()
    progs = _programs(ci.scan_python(src, "t.py"))
    assert set(progs) == {"xdotool", "ip", "rosbag", "Xvfb", "roslaunch", "rostest"}


def test_shell_scan_skips_quotes_heredocs_builtins_and_arithmetic():
    text = '''#!/usr/bin/env bash
step() { "$@"; }
n=$((n + 1))
echo "rosservice is not called here; (nor) this"
python3 - <<'EOF'
import ip_is_not_a_command
EOF
step "lint (ruff)" .venv/bin/ruff check src
timeout 5 xdotool key p && ./rosenv roslaunch trajectory_tracking sim.launch
FOO=1 rosnode list | grep -q x  # roswtf in a comment
'''
    progs = _programs(ci.scan_shell(text, "t.sh"))
    assert progs == ["python3", ".venv/bin/ruff", "xdotool", "roslaunch", "rosnode", "grep"]
    res = [(u.name, u.extra) for u in ci.scan_shell(text, "t.sh") if u.kind == "resource"]
    assert res == [("trajectory_tracking", "sim.launch")]


def test_markdown_scan_reads_bash_blocks_and_inline_commands_only():
    md = (DATA / "scan_sample_md.txt").read_text()
    uses = list(ci.scan_markdown(md, "d.md"))
    assert _programs(uses) == ["rosservice", "rosrun", "roslaunch"]
    assert [(u.kind, u.name, u.extra) for u in uses if u.kind != "program"] == [
        ("node", "trajectory_tracking", "simulate"), ("resource", "trajectory_tracking", "hardware.launch")]


STATUS = """Package: a
Status: install ok installed
Depends: b (>= 1), c | d, virt

Package: b
Status: install ok installed
Pre-Depends: e

Package: d
Status: install ok installed

Package: e
Status: install ok installed

Package: p
Status: install ok installed
Provides: virt (= 1)

Package: x
Status: install ok installed
Recommends: a

Package: gone
Status: deinstall ok config-files
"""


def test_closure_follows_depends_alternatives_and_virtuals_not_recommends():
    installed = ci.parse_status(STATUS)
    assert "gone" not in installed
    assert ci.dependency_closure(["a"], installed) == {"a", "b", "d", "e", "p"}
    assert ci.dependency_closure(["x"], installed) == {"x"}  # Recommends are not installed
