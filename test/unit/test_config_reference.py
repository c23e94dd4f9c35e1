"""config/*.yaml is each node's complete reference: it matches the code's declarations exactly.

For every node of :data:`trajectory_tracking.params.NODES`: the names in its YAML files (active
and commented out) are the declared names; an active line's value is the declared default (of
the declared type), a commented-out line a parameter declared without default; the
``[unit]`` and the range of each line's comment are the declared ones; every line says what
the parameter means. Besides: the robot model agrees with ``model.BURGER``, the executor's
control declarations agree with ``ExecutorParams`` (defaults and the ranges its validation
enforces), the nodes read exactly their declared parameters through ``get_param``, and the
launch files load the references and set only declared parameters, with arg defaults that do
not contradict them.

Runs without ROS and without PyYAML (the Python 3.8 core run): the simple line format is
parsed here; where PyYAML is importable, its reading (what ``rosparam load`` sees) is
compared with this parser's.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import pytest

from trajectory_tracking import params as P
from trajectory_tracking.errors import ParameterError
from trajectory_tracking.executor import ExecutorParams
from trajectory_tracking.model import BURGER

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
NODE_SOURCES = ROOT / "src" / "trajectory_tracking" / "nodes"

ENTRY = re.compile(r"^(?P<hash>#\s*)?(?P<name>[a-z][a-z0-9_]*):\s+(?P<value>\S.*?)\s+#\s+(?P<comment>\S.*)$")
UNIT = re.compile(r"^\[(?P<unit>[^\]]+)\]\s*(?P<rest>.*)$")
NUMBER = r"-?\d+(?:\.\d*)?(?:e[-+]?\d+)?"
RANGE = re.compile(rf"^(?:(?:>|>=|<|<=) {NUMBER}|in [\[(]{NUMBER}, {NUMBER}[\])]"
                   r"|[\w/.-]+(?: \| [\w/.-]+)+|non-empty)$")


@dataclass
class Entry:
    """One parameter line of a reference."""

    file: str
    line: int
    active: bool
    value: Any
    unit: str
    range: str
    meaning: str


def scalar(text: str) -> Any:
    """A YAML scalar of the references' subset: true/false, int, float, quoted or plain string."""
    if text in ("true", "false"):
        return text == "true"
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "\"'":
        return text[1:-1]
    if re.fullmatch(r"-?\d+", text):
        return int(text)
    if re.fullmatch(r"-?(?:\d+\.\d*|\.\d+)(?:[eE][-+]?\d+)?", text):
        return float(text)
    return text


def parse_reference(path: Path) -> Dict[str, Entry]:
    """The parameter lines of one reference file, by name (fails on a duplicate)."""
    out: Dict[str, Entry] = {}
    for i, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        m = ENTRY.match(raw)
        if m is None:
            assert raw.startswith(("#", " ")) or not raw.strip() or ":" not in raw, \
                f"{path.name}:{i}: a parameter line without its comment: {raw!r}"
            continue
        comment = m["comment"]
        um = UNIT.match(comment)
        unit, rest = (um["unit"], um["rest"]) if um else ("", comment)
        head, sep, tail = rest.partition(";")
        if sep and RANGE.match(head.strip()):
            rng, meaning = head.strip(), tail.strip()
        else:
            rng, meaning = "", rest.strip().lstrip(";").strip()
        name = m["name"]
        assert name not in out, f"{path.name}:{i}: {name} listed twice"
        out[name] = Entry(path.name, i, m["hash"] is None, scalar(m["value"]), unit, rng, meaning)
    return out


def reference(node: str) -> Dict[str, Entry]:
    """Every parameter line of a node's reference files (no name in two files)."""
    out: Dict[str, Entry] = {}
    for fname in P.CONFIG_FILES[node]:
        entries = parse_reference(CONFIG / fname)
        both = set(out) & set(entries)
        assert not both, f"{node}: {sorted(both)} in two of {P.CONFIG_FILES[node]}"
        out.update(entries)
    return out


def within(decl: P.Param, value: Any) -> bool:
    """Whether ``value`` is admissible for ``decl`` (type and range)."""
    if decl.choices is not None:
        return value in decl.choices
    if decl.kind in (int, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return False
        lo, hi = decl.minimum, decl.maximum
        return ((lo is None or (value > lo if decl.exclusive_minimum else value >= lo))
                and (hi is None or (value < hi if decl.exclusive_maximum else value <= hi)))
    return isinstance(value, decl.kind) and (decl.allow_empty or value != "")


NODE_NAMES = sorted(P.NODES)


@pytest.mark.parametrize("node", NODE_NAMES)
def test_reference_names_defaults_units_ranges(node: str) -> None:
    """The YAML lists exactly the declared parameters, each with its default, unit, range, meaning."""
    decls = P.declared(node)
    ref = reference(node)
    assert len(decls) == len(P.NODES[node]), f"{node}: a name declared twice"
    missing, extra = sorted(set(decls) - set(ref)), sorted(set(ref) - set(decls))
    assert not missing and not extra, \
        f"{node}: declared but not in the YAML {missing}, in the YAML but not declared {extra}"
    for name, d in decls.items():
        e = ref[name]
        where = f"{e.file}:{e.line} {name}"
        assert e.active == (d.default is not None), \
            f"{where}: a parameter with a default is an active line, one without (optional) is commented out"
        if e.active:
            assert type(e.value) is d.kind and e.value == d.default, \
                f"{where}: YAML {e.value!r} ({type(e.value).__name__}), declared {d.default!r}" \
                f" ({d.kind.__name__})"
        else:
            assert within(d, e.value), f"{where}: the commented-out example {e.value!r} is not admissible"
        if d.kind in (int, float):
            assert d.unit, f"{name}: a number needs a unit ('{P.DIMENSIONLESS}' when dimensionless)"
        else:
            assert d.unit == "", f"{name}: only numbers have a unit"
        assert e.unit == d.unit, f"{where}: unit [{e.unit}] in the YAML, [{d.unit}] declared"
        assert e.range == d.range_text(), \
            f"{where}: range {e.range!r} in the YAML, {d.range_text()!r} declared"
        assert e.meaning, f"{where}: say what it means"
        if d.default is not None:
            assert within(d, d.default), f"{name}: the default {d.default!r} is out of its own range"


@pytest.mark.parametrize("node", NODE_NAMES)
def test_pyyaml_reads_what_this_parser_reads(node: str) -> None:
    """What ``rosparam load`` gets (PyYAML) is the active lines, with the same values."""
    yaml = pytest.importorskip("yaml")
    ref = reference(node)
    loaded: Dict[str, Any] = {}
    for fname in P.CONFIG_FILES[node]:
        loaded.update(yaml.safe_load((CONFIG / fname).read_text(encoding="utf-8")) or {})
    active = {n: e.value for n, e in ref.items() if e.active}
    assert loaded == active
    assert all(type(loaded[n]) is type(v) for n, v in active.items())


def test_robot_model_is_burger() -> None:
    """config/burger.yaml (and the simulators' copies of ℓ and the limits) equal model.BURGER."""
    burger = {n: e.value for n, e in parse_reference(CONFIG / "burger.yaml").items()}
    assert burger == {"l_m": BURGER.l, "v_max_mps": BURGER.v_max, "w_max_radps": BURGER.w_max}
    sim = {n: e.value for n, e in parse_reference(CONFIG / "robot_sim.yaml").items()}
    assert (sim["v_max_mps"], sim["w_max_radps"], sim["base_point_offset_m"]) == \
        (BURGER.v_max, BURGER.w_max, BURGER.l)
    assert parse_reference(CONFIG / "mocap_sim.yaml")["base_point_offset_m"].value == BURGER.l
    assert ExecutorParams().limits == BURGER


def test_executor_control_declarations_are_executor_params() -> None:
    """The control declarations are ExecutorParams' fields, with its defaults."""
    assert tuple(d.name for d in P.EXECUTOR_CONTROL) == P.control_names()
    ep = ExecutorParams()
    for d in P.EXECUTOR_CONTROL:
        assert getattr(ep, d.name) == d.default, d.name


def _accepts(name: str, value: Any) -> bool:
    try:
        ExecutorParams.from_mapping({name: value})
    except ParameterError as exc:
        assert str(exc).startswith(name + ":"), exc
        return False
    return True


@pytest.mark.parametrize("decl", P.EXECUTOR_CONTROL, ids=lambda d: d.name)
def test_executor_control_ranges_are_what_executor_params_enforces(decl: P.Param) -> None:
    """Each declared bound is ExecutorParams' (inclusive/exclusive as declared), each choice accepted."""
    if decl.choices is not None:
        assert all(_accepts(decl.name, c) for c in decl.choices)
        assert not _accepts(decl.name, "no_such_choice")
        return
    step = 1e-9
    if decl.minimum is not None:
        assert _accepts(decl.name, decl.minimum) == (not decl.exclusive_minimum), "at the minimum"
        assert not _accepts(decl.name, decl.minimum - step), "below the minimum"
    if decl.maximum is not None:
        assert _accepts(decl.name, decl.maximum) == (not decl.exclusive_maximum), "at the maximum"
        assert not _accepts(decl.name, decl.maximum + step), "above the maximum"
    assert not _accepts(decl.name, float("nan"))


NODE_FILES = {"executor": "executor.py", "robot_sim": "robot_sim.py", "mocap_sim": "mocap_sim.py",
              "link": "link.py", "planner": "planner.py", "check_hardware": "check_hardware.py",
              "wait_nodes": "wait_nodes.py"}
NODE_HELPERS = {"executor": ("diagnostics.py", "executor_publish.py", "executor_loop.py", "executor_end.py"),
                "planner": ("planner_config.py",)}
"""Modules of a node's ROS layer besides its main one that read some of its parameters."""


@pytest.mark.parametrize("node", NODE_NAMES)
def test_nodes_read_exactly_their_declared_parameters(node: str) -> None:
    """No private parameter read by name outside the declarations; every declaration read."""
    src = "\n".join((NODE_SOURCES / f).read_text(encoding="utf-8")
                    for f in (NODE_FILES[node], *NODE_HELPERS.get(node, ())))
    literal = re.findall(r"get_param\(\s*f?[\"']~\w+", src)
    assert not literal, f"{node}: parameters read by a literal name, not a declaration: {literal}"
    used = set(re.findall(r"\bPARAMS\[\"(\w+)\"\]", src))
    decls = P.declared(node)
    assert used <= set(decls), f"{node}: undeclared {sorted(used - set(decls))}"
    read_in_a_loop = set(P.control_names()) if node == "executor" else set()
    unread = sorted(set(decls) - used - read_in_a_loop)
    assert not unread, f"{node}: declared but never read: {unread}"


# --------------------------------------------------------------------------- launch files

LAUNCHES = ["launch/sim.launch", "launch/robot.launch", "launch/hardware.launch", "launch/hand_drawn.launch"]
ARG_REF = re.compile(r"^\"?\$\(arg (\w+)\)\"?$")

DELIBERATE = {
    ("launch/robot.launch", "robot_sim", "initial_pose_from_trajectory"): "the run's trajectory (circle_tb3)",
    ("launch/robot.launch", "robot_sim", "initial_offset_x_m"): "start 5 cm off: a visible convergence",
    ("launch/hardware.launch", "executor", "trajectory"): "the run's trajectory (circle_tb3)",
}
"""Launch args whose default sets a parameter to something else than its YAML default, on purpose."""


def _launch_settings(path: Path) -> List[Tuple[str, str, Optional[str], bool]]:
    """``(node type, parameter, arg name or None, conditional)`` for every parameter a node tag sets."""
    out = []
    for node in ET.parse(path).getroot().iter("node"):
        kind = node.get("type", "")
        if node.get("pkg") != "trajectory_tracking" or kind not in P.NODES:
            continue
        for el in node:
            cond = "if" in el.attrib or "unless" in el.attrib
            if el.tag == "param":
                m = ARG_REF.match(el.get("value", ""))
                out.append((kind, el.get("name", ""), m[1] if m else None, cond))
            elif el.tag == "rosparam" and el.get("command", "load") == "load" and "file" not in el.attrib:
                text = (el.text or "").strip()
                if text.startswith("$(arg") or not text:  # a pass-through dict (*_extra)
                    continue
                for line in text.splitlines():
                    key, _, val = line.strip().partition(":")
                    m = ARG_REF.match(val.strip())
                    out.append((kind, key.strip(), m[1] if m else None, cond))
    return out


@pytest.mark.parametrize("launch", LAUNCHES)
def test_launch_loads_the_references_and_sets_only_declared_parameters(launch: str) -> None:
    """Each node tag loads its config files in order; every parameter set is declared."""
    root = ET.parse(ROOT / launch).getroot()
    for node in root.iter("node"):
        kind = node.get("type", "")
        if node.get("pkg") != "trajectory_tracking" or kind not in P.NODES:
            continue
        files = [Path(el.get("file", "")).name for el in node.findall("rosparam") if "file" in el.attrib]
        want = list(P.CONFIG_FILES[kind])
        assert files == want, f"{launch}: node {kind} loads {files}, its reference is {want}"
    for kind, name, _arg, _cond in _launch_settings(ROOT / launch):
        assert name in P.declared(kind), f"{launch}: {kind} has no parameter {name!r}"


@pytest.mark.parametrize("launch", LAUNCHES)
def test_launch_arg_defaults_agree_with_the_references(launch: str) -> None:
    """An arg that sets a parameter defaults to the YAML's value (or is a listed deliberate choice)."""
    root = ET.parse(ROOT / launch).getroot()
    defaults = {a.get("name"): a.get("default") for a in root.findall("arg") if "default" in a.attrib}
    for kind, name, arg, cond in _launch_settings(ROOT / launch):
        decl = P.declared(kind)[name]
        raw = defaults.get(arg) if arg else None
        if raw is None or "$(" in raw or cond or decl.default is None:
            continue  # derived, conditional (unset: the YAML's) or optional
        value = scalar(raw)
        if decl.kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if decl.kind is str:
            value = raw
        if (launch, kind, name) in DELIBERATE:
            assert value != decl.default, f"{launch}: {kind}/{name} is no longer a deliberate override"
            continue
        assert value == decl.default, \
            f"{launch}: arg {arg} defaults to {raw!r}, {kind}'s reference says {name}: {decl.default!r}"


def test_robot_launch_assumed_noise_floor_is_the_executor_reference() -> None:
    """robot.launch's (sim.launch's, multi.launch's) executor noise bounds: max(robot's noise,
    executor.yaml's value), that value."""
    text = (ROOT / "launch/robot.launch").read_text(encoding="utf-8")
    decls = P.declared("executor")
    for arg, name in (("noise_v", "noise_v_max_mps"), ("noise_w", "noise_w_max_radps")):
        m = re.search(rf"max\(float\(arg\('{arg}'\)\), ({NUMBER})\)", text)
        assert m is not None, f"robot.launch: no max(float(arg('{arg}')), ...) for {name}"
        assert float(m[1]) == decls[name].default, \
            f"robot.launch: floor {m[1]} for {name}, executor.yaml: {decls[name].default}"
