#!/usr/bin/env python3
"""Every program and Python package that the project calls must be installed by ``make setup``.

Scans test/ tools/ bench/ scripts/ src/ .ci/ the Makefile, the launch and rostest files and the
docs (README.md, docs/*.md: ``bash`` blocks and inline commands) for

- programs called: subprocess argument lists, ``shutil.which("X")`` (and helpers around it),
  shell command words, documented commands (``rosservice call ...``, ``rosrun PKG NODE``,
  ``roslaunch PKG FILE``), ``<node pkg= type=>`` / ``<test pkg= type=>`` in launch files;
- Python modules imported (top level).

and proves each one is provided by a Debian package in the dependency closure of the Makefile's
APT_PACKAGES (``apt-cache depends --recurse``, plus Debian's Essential packages and the documented
bootstrap packages make, git, ca-certificates), by the venv (``.venv``, requirements*.txt) or by
the repository / catkin workspace. Programs are looked up on a fresh machine's PATH (the venv,
then /usr/sbin:/usr/bin:/sbin:/bin: nothing in /usr/local or a user's home counts). A file found
but owned by no closure package fails, naming its owner. Run inside ./rosenv (``make
check-installs``; a step of ``make test``). Closing line: ``check_installs: N passed, N failed``.
"""

from __future__ import annotations

import argparse
import ast
import importlib.util
import os
import re
import shlex
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Dict, Iterable, Iterator, List, Optional, Set, Tuple

ROOT = Path(__file__).resolve().parents[1]
VENV = ROOT / ".venv"
REPO_MODULE_DIRS = ("test/rostest", "test/multihost", "bench", "tools")
"""Folders of the repository whose modules a script may import after adding them to ``sys.path``."""

FRESH_PATH = [str(VENV / "bin"), "/usr/sbin", "/usr/bin", "/sbin", "/bin"]
BOOTSTRAP = ("make", "git", "ca-certificates", "apt")  # what the README asks for before `make setup`
PKG = "trajectory_tracking"

# Called or documented, deliberately NOT installed by `make setup`; each with the reason and where
# the docs say how to install it. Anything else missing fails.
OPTIONAL: Dict[str, str] = {
    "rviz": "optional viewer (rviz:=true); README: apt-get install rviz (pulls in Qt and OGRE)",
    "vrpn_client_ros": "hardware.launch only, not packaged for Debian 12; "
                       "Ubuntu: rosdep / ros-noetic-vrpn-client-ros",
    "turtlebot3_bringup": "runs on the robot (Ubuntu + ROS Noetic), not on this PC",
    "vrpn_client_node": "vrpn_client_ros' node (hardware.launch only)",
    "rqt_reconfigure": "a Qt GUI not packaged for Debian 12 (Ubuntu: ros-noetic-rqt-reconfigure); "
                       "dynparam, installed, does the same from the shell",
    "sudo": "only in docs for non-root users of other distributions",
    "rosdep": "the Ubuntu + Noetic route's tool (docs/INSTALL.md), not used by make setup",
    "catkin_make_isolated": "alternative build tool mentioned in docs",
    "mmdebstrap": "installed by tools/fresh_root_check.sh itself (make fresh-check, on demand)",
    "chroot": "coreutils' chroot, in /usr/sbin (tools/fresh_root_check.sh)",
    "pip3": "the Ubuntu route's pip (python3-pip); make setup uses the venv's pip",
    "mount": "tools/fresh_root_check.sh (make fresh-check, on demand) installs it with mmdebstrap",
    "umount": "tools/fresh_root_check.sh (make fresh-check, on demand) installs it with mmdebstrap",
}

SHELL_WORDS = set(
    "if then else elif fi for while until do done case esac in function select time ! [[ ]] { } "
    "alias bg bind break builtin caller cd command compgen complete continue declare dirs disown "
    "echo enable eval exec exit export false fc fg getopts hash help history jobs kill let local "
    "logout mapfile popd printf pushd pwd read readarray readonly return set shift shopt source "
    "suspend test trap true type typeset ulimit umask unalias unset wait . : [".split()
)
PREFIX_WORDS = {"exec", "command", "nohup", "env", "time", "then", "do", "else", "!", "sudo"}
# inline doc spans: only these command words count (prose spans like `import numpy` do not)
DOC_COMMAND = re.compile(
    r"^(ros\w+|rqt\w*|catkin\w*|roswtf|rviz|xdotool|Xvfb|xvfb-run|xwd|convert|pdftoppm|tmux|"
    r"apt-get|pip3?|python3|make|mmdebstrap)$"
)


# ------------------------------------------------------------------------------ Debian side
def apt_packages() -> List[str]:
    """The Makefile's APT_PACKAGES (``make print-apt-packages``)."""
    out = subprocess.run(["make", "--no-print-directory", "-s", "-C", str(ROOT), "print-apt-packages"],
                         capture_output=True, text=True, check=True).stdout
    return out.split()


def parse_status(text: str) -> Dict[str, Dict[str, str]]:
    """Installed packages of a dpkg status file: name -> its fields (Depends, Provides...)."""
    pkgs: Dict[str, Dict[str, str]] = {}
    for block in text.split("\n\n"):
        fields: Dict[str, str] = {}
        key = ""
        for line in block.splitlines():
            if line[:1].isspace() and key:
                fields[key] += " " + line.strip()
            elif ":" in line:
                key, _, value = line.partition(":")
                fields[key] = value.strip()
        if fields.get("Package") and fields.get("Status", "").endswith(" installed"):
            pkgs[fields["Package"]] = fields
    return pkgs


def dependency_closure(roots: Iterable[str], installed: Dict[str, Dict[str, str]]) -> Set[str]:
    """The installed packages that ``roots`` need (Pre-Depends and Depends, recursively).

    No Recommends (``make setup`` installs with --no-install-recommends); what ``apt-cache depends
    --recurse --installed --no-recommends`` lists, read from dpkg's status file (faster). An
    alternative (a | b) or a virtual package counts through the installed packages that satisfy it.
    """
    providers: Dict[str, Set[str]] = {}
    for name, fields in installed.items():
        providers.setdefault(name, set()).add(name)
        for prov in fields.get("Provides", "").split(","):
            if prov.strip():
                providers.setdefault(prov.split("(")[0].strip().split(":")[0], set()).add(name)
    seen: Set[str] = set()
    todo = [r for r in roots if r in installed]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        for field in ("Pre-Depends", "Depends"):
            for dep in installed[name].get(field, "").split(","):
                for alt in dep.split("|"):
                    alt_name = alt.split("(")[0].strip().split(":")[0]
                    todo.extend(providers.get(alt_name, ()))
    return seen


def _usrmerge(path: str) -> List[str]:
    out = [path]
    for d in ("/bin/", "/sbin/", "/lib/", "/lib64/"):
        if path.startswith(d):
            out.append("/usr" + path)
        if path.startswith("/usr" + d):
            out.append(path[4:])
    return out


def package_files(packages: Iterable[str], info: Path = Path("/var/lib/dpkg/info")) -> Dict[str, str]:
    """Map path -> package, for the installed files of ``packages`` (dpkg's .list files)."""
    owner: Dict[str, str] = {}
    lists: Dict[str, Path] = {}
    for f in info.glob("*.list"):
        lists[f.stem.split(":")[0]] = f
    for pkg in packages:
        f = lists.get(pkg)
        if f is None:
            continue
        for line in f.read_text(errors="replace").splitlines():
            for p in _usrmerge(line):
                owner.setdefault(p, pkg)
    return owner


def dpkg_owner(path: str) -> str:
    """The Debian package that owns ``path`` (``dpkg -S``), for the message of a failure."""
    for p in _usrmerge(path):
        r = subprocess.run(["dpkg", "-S", p], capture_output=True, text=True)
        if r.returncode == 0:
            return r.stdout.split(":")[0]
    return "no Debian package"


# ------------------------------------------------------------------------------ scanning
class Use:
    """A program, ROS node or Python module used at ``where``."""

    def __init__(self, kind: str, name: str, where: str, extra: str = "") -> None:
        self.kind, self.name, self.where, self.extra = kind, name, where, extra


def _dotted(node: ast.AST) -> str:
    """``shutil.which`` for an Attribute/Name chain ('' for anything else; ast.unparse is 3.9+)."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return f"{base}.{node.attr}" if base else ""
    return ""


def _const(node: ast.AST) -> Optional[str]:
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


def _command_of_list(node: ast.AST) -> Optional[str]:
    """The program of a literal argument list.

    ``["xdotool", ...]`` -> xdotool; ``[str(ROOT / "rosenv"), "roslaunch", ...]`` -> roslaunch.
    """
    if not isinstance(node, (ast.List, ast.Tuple)) or not node.elts:
        return None
    first = _const(node.elts[0])
    if first is not None:
        return first
    if "rosenv" in ast.dump(node.elts[0]) and len(node.elts) > 1:
        return _const(node.elts[1])
    return None  # sys.executable, a variable: not a program name


def scan_python(source: str, where: str) -> Iterator[Use]:
    """Programs called (subprocess lists, shutil.which, which-helpers) and top-level imports."""
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return
    lists: Dict[str, ast.AST] = {}
    which_helpers: Set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
            lists[node.targets[0].id] = node.value
        if isinstance(node, ast.FunctionDef) and node.args.args:
            param = node.args.args[0].arg
            for sub in ast.walk(node):
                if (isinstance(sub, ast.Call) and _dotted(sub.func) == "shutil.which" and sub.args
                        and isinstance(sub.args[0], ast.Name) and sub.args[0].id == param):
                    which_helpers.add(node.name)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield Use("module", a.name.split(".")[0], f"{where}:{node.lineno}")
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield Use("module", node.module.split(".")[0], f"{where}:{node.lineno}")
        elif isinstance(node, ast.Call):
            func = _dotted(node.func)
            at = f"{where}:{node.lineno}"
            if func == "shutil.which" and node.args and _const(node.args[0]):
                yield Use("program", str(_const(node.args[0])), at)
            elif func in which_helpers and node.args and _const(node.args[0]):
                yield Use("program", str(_const(node.args[0])), at)
            elif (func.startswith("subprocess.") or func.startswith("os.exec")) and node.args:
                arg = node.args[0] if func.startswith("subprocess.") else node.args[-1]
                if isinstance(arg, ast.Name) and arg.id in lists:
                    arg = lists[arg.id]
                prog = _command_of_list(arg)
                if prog is not None:
                    yield Use("program", prog, at)


def _segments(line: str) -> Iterator[str]:
    for seg in re.split(r"\|\||&&|[;|&`()]|\$\(", line):
        if seg.strip():
            yield seg.strip()


def command_words(line: str, functions: Set[str] = frozenset()) -> Iterator[List[str]]:  # type: ignore[assignment]
    """The commands of one shell line: each as its words, leading assignments and prefixes dropped."""
    if line.lstrip().startswith("#"):
        return
    line = re.sub(r"\s#.*$", "", line)
    line = re.sub(r"\$?\(\([^()]*\)\)", "0", line)  # arithmetic: $((a + 1)), ((i--))
    for seg in _segments(line):
        try:
            words = shlex.split(seg)
        except ValueError:
            words = seg.split()
        while words and (re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", words[0]) or words[0] in PREFIX_WORDS):
            words = words[1:]
        if words and words[0] == "timeout" and len(words) > 2:
            words = words[2:]
        if words and words[0] in ("./rosenv", "rosenv") and len(words) > 1:
            words = words[1:]
        if words and words[0] == "step" and "step" in functions and len(words) > 2:
            words = words[2:]
        if not words or words[0] in SHELL_WORDS or words[0] in functions:
            continue
        if not re.match(r"^[A-Za-z_./][\w.+/-]*$", words[0]) or words[0].endswith("Q"):
            continue  # not a command name: a number, a redirection, an assignment, a quoted string
        yield words


def _ros_uses(words: List[str], at: str) -> Iterator[Use]:
    """``rosrun PKG NODE``, ``roslaunch PKG FILE``, ``rostest PKG FILE``: the node or file used."""
    prog = words[0]
    args: List[str] = []
    skip = False
    for w in words[1:]:
        if skip:
            skip = False
        elif w in ("-p", "--port"):
            skip = True
        elif not w.startswith("-") and ":=" not in w:
            args.append(w)
    if prog == "rosrun" and len(args) >= 2:
        yield Use("node", args[0], at, args[1])
    elif prog in ("roslaunch", "rostest", "roslaunch-check") and len(args) >= 2 and "/" not in args[0]:
        yield Use("resource", args[0], at, args[1])


def unquote_shell(text: str) -> str:
    """Shell text with quoted strings replaced by ``Q`` and heredoc bodies dropped (lines kept)."""
    out: List[str] = []
    i, n, quote = 0, len(text), ""
    heredoc: List[str] = []
    while i < n:
        c = text[i]
        if quote:
            if c == "\\" and quote == '"':
                i += 2
                continue
            if c == quote:
                quote = ""
            elif c == "\n":
                out.append("\n")
            i += 1
            continue
        if c == "#" and (i == 0 or text[i - 1] in " \t\n;"):
            j = text.find("\n", i)
            i = n if j < 0 else j
            continue
        if c in "'\"":
            quote = c
            out.append("Q")
            i += 1
            continue
        m = re.match(r"<<-?\s*['\"]?(\w+)['\"]?", text[i:])
        if m:
            heredoc.append(m.group(1))
            i += m.end()
            continue
        if c == "\n" and heredoc:
            out.append("\n")
            end = heredoc.pop(0)
            j = i + 1
            while j < n:
                k = text.find("\n", j)
                k = n if k < 0 else k
                out.append("\n")
                if text[j:k].strip() == end:
                    break
                j = k + 1
            i = k
            continue
        out.append(c)
        i += 1
    return "".join(out)


def scan_shell(text: str, where: str, recipe_only: bool = False) -> Iterator[Use]:
    """Programs a shell script (or, ``recipe_only``, a Makefile's recipes) calls."""
    functions = set(re.findall(r"^\s*([A-Za-z_][\w-]*)\s*\(\)", text, re.M))
    if recipe_only:  # Makefile: only recipe lines, with the variables this Makefile defines
        lines = []
        for line in text.splitlines():
            if line.startswith("\t"):
                line = line.strip().lstrip("@-+")
                line = (line.replace("$(PY)", ".venv/bin/python").replace("$(ROSENV)", "./rosenv")
                        .replace("$(MAKE)", "make").replace("$(VENV)", ".venv").replace("$(ROOT)", "."))
                line = re.sub(r"\$\(([A-Z_]+)\)", r"$\1", line).replace("$$", "$")
            else:
                line = ""
            lines.append(line)
        text = "\n".join(lines)
    text = unquote_shell(text).replace("\\\n", " \n")  # keep numbering: continuation -> own line
    for n, line in enumerate(_join_continuations(text), 1):
        for words in command_words(line, functions):
            if words[0] == "Q":
                continue
            yield Use("program", words[0], f"{where}:{n}")
            yield from _ros_uses(words, f"{where}:{n}")


def _join_continuations(text: str) -> List[str]:
    """Lines, a line ending in a backslash joined with the next (the joined one left empty)."""
    lines = text.split("\n")
    out: List[str] = []
    carry = ""
    for line in lines:
        if line.rstrip().endswith("\\"):
            carry += line.rstrip()[:-1] + " "
            out.append("")
            continue
        out.append(carry + line)
        carry = ""
    if carry:
        out.append(carry)
    # a joined command is reported on its last line; good enough for a location
    return out


def scan_markdown(text: str, where: str) -> Iterator[Use]:
    """Documented commands: every command of a ``bash`` block, inline spans that start with a tool."""
    in_bash = in_other = False
    carry = ""
    for n, line in enumerate(text.splitlines(), 1):
        if line.startswith("```"):
            if in_bash or in_other:
                in_bash = in_other = False
            elif line.strip() in ("```bash", "```sh", "```shell", "```console"):
                in_bash = True
            else:
                in_other = True
            continue
        if in_other:
            continue
        at = f"{where}:{n}"
        if in_bash and line.rstrip().endswith("\\"):
            carry += line.rstrip()[:-1] + " "
            continue
        if in_bash:
            line, carry = carry + line, ""
        spans = [line] if in_bash else re.findall(r"`([^`]+)`", line)
        for span in spans:
            span = re.sub(r"^\s*\$ ", "", span)
            for words in command_words(span):
                if not in_bash and (not DOC_COMMAND.match(words[0]) or len(words) < 2):
                    continue
                yield Use("program", words[0], at)
                yield from _ros_uses(words, at)


def scan_launch(path: Path, where: str) -> Iterator[Use]:
    """The ``<node>`` and ``<test>`` executables of a launch or rostest file."""
    try:
        tree = ET.parse(path)
    except ET.ParseError:
        return
    for el in tree.iter():
        if el.tag in ("node", "test") and el.get("pkg") and el.get("type"):
            yield Use("node", el.get("pkg", ""), where, el.get("type", ""))


def _is_python(path: Path) -> bool:
    if path.suffix == ".py":
        return True
    with path.open("rb") as f:
        first = f.readline(200)
    return first.startswith(b"#!") and b"python" in first


def scan_repo(root: Path = ROOT) -> List[Use]:
    """Every use in the repository's code, scripts, launch files, Makefile and docs."""
    uses: List[Use] = []
    for top in ("test", "tools", "bench", "scripts", "src", ".ci"):
        for path in sorted((root / top).rglob("*")):
            if not path.is_file() or "__pycache__" in path.parts:
                continue
            rel = str(path.relative_to(root))
            if _is_python(path):
                uses += scan_python(path.read_text(errors="replace"), rel)
            elif path.suffix == ".sh" or path.read_bytes()[:20].startswith(
                    (b"#!/usr/bin/env bash", b"#!/bin/bash")):
                uses += scan_shell(path.read_text(errors="replace"), rel)
            elif path.suffix in (".launch", ".test"):
                uses += scan_launch(path, rel)
    for path in sorted((root / "launch").rglob("*.launch")):
        uses += scan_launch(path, str(path.relative_to(root)))
    cmake = (root / "CMakeLists.txt").read_text()
    if re.search(r"^\s*project\((?![^)]*LANGUAGES\s+NONE)", cmake, re.M | re.I):
        # CMake's project() enables C and C++: catkin_make needs both compilers
        line = cmake[:cmake.lower().index("project(")].count("\n") + 1
        uses += [Use("program", cc, f"CMakeLists.txt:{line}") for cc in ("cc", "c++")]
    uses += scan_shell((root / "rosenv").read_text(), "rosenv")
    uses += scan_shell((root / "Makefile").read_text(), "Makefile", recipe_only=True)
    for md in [root / "README.md", *sorted((root / "docs").glob("*.md"))]:
        uses += scan_markdown(md.read_text(errors="replace"), str(md.relative_to(root)))
    return uses


# ------------------------------------------------------------------------------ proving
class Prover:
    """Where a program, module or ROS resource comes from, given the closure's packages."""

    def __init__(self, closure: Set[str]) -> None:
        self.closure = closure
        self.files = package_files(closure)

    def _owned(self, path: str) -> Optional[str]:
        for p in {path, os.path.realpath(path)}:
            for q in _usrmerge(p):
                if q in self.files:
                    return f"Debian package {self.files[q]}"
        return None

    def path(self, path: str) -> Tuple[bool, str]:
        """A file: in the venv, the workspace, the repository, or a closure package's."""
        p = Path(os.path.abspath(path))
        if VENV in p.parents:
            return True, "the venv"
        p = p.resolve()
        for base, what in ((VENV, "the venv"), (ROOT / ".ws", "the workspace"), (ROOT, "the repository")):
            if base in p.parents or p == base:
                return True, what
        owned = self._owned(path)
        if owned:
            return True, owned
        return False, f"{path} is from {dpkg_owner(path)}, not from APT_PACKAGES' closure"

    def program(self, name: str) -> Tuple[bool, str]:
        """A program by name (looked up on a fresh PATH) or by path."""
        if "/" in name:
            p = (ROOT / name) if not name.startswith("/") else Path(name)
            if not p.exists():
                return False, f"{name} does not exist (a fresh clone after make setup)"
            return self.path(str(p))
        for d in FRESH_PATH:
            cand = os.path.join(d, name)
            if os.path.isfile(cand) and os.access(cand, os.X_OK):
                return self.path(cand)
        return False, "not installed (not on a fresh PATH: venv, /usr/sbin, /usr/bin, /sbin, /bin)"

    def module(self, name: str, where: str) -> Tuple[bool, str]:
        """A top-level Python module imported at ``where``."""
        if name in sys.builtin_module_names or name == "__future__":
            return True, "built in"
        here = ROOT / where.split(":")[0]
        if (here.parent / f"{name}.py").exists() or (here.parent / name).is_dir():
            return True, "the repository (a sibling module)"
        for folder in REPO_MODULE_DIRS:  # helpers a bench or test puts on sys.path from the repository
            if (ROOT / folder / f"{name}.py").exists():
                return True, f"the repository ({folder}/)"
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        if spec is None:
            return False, "not importable"
        origin = spec.origin if spec.origin not in (None, "namespace") else None
        if origin is None and spec.submodule_search_locations:
            origin = next(iter(spec.submodule_search_locations))
        if origin in (None, "built-in", "frozen"):
            return True, "built in"
        return self.path(str(origin))

    def ros(self, use: Use) -> Tuple[bool, str]:
        """A ROS node (``rosrun``, ``<node>``) or a launch/test file of a ROS package."""
        import rospkg  # from python3-rospkg (a dependency of python3-rospy)

        if not hasattr(self, "rospack"):
            self.rospack = rospkg.RosPack()
        try:
            pkg_dir = self.rospack.get_path(use.name)
        except rospkg.ResourceNotFound:
            return False, f"ROS package {use.name} not found"
        if use.kind == "node":
            from roslib.packages import find_node

            found = find_node(use.name, use.extra, rospack=self.rospack)
            if not found:
                return False, f"no node {use.extra} in ROS package {use.name}"
            return self.path(found[0])
        if use.name == PKG:  # our own launch/test files: in the repository
            name = os.path.basename(use.extra)
            hits = [str(p) for top in ("launch", "test") for p in (ROOT / top).rglob(name)]
        else:
            from roslib.packages import find_resource

            hits = find_resource(use.name, os.path.basename(use.extra), rospack=self.rospack)
        if not hits:
            return False, f"no file {use.extra} in ROS package {use.name} ({pkg_dir})"
        return self.path(hits[0])


def main(argv: Optional[List[str]] = None) -> int:
    """Scan, prove, print the failures (``-v``: everything) and the closing line; 1 on a failure."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-v", "--verbose", action="store_true", help="print every item, not only failures")
    args = ap.parse_args(argv)
    installed = parse_status(Path("/var/lib/dpkg/status").read_text(errors="replace"))
    essential = [n for n, f in installed.items() if f.get("Essential") == "yes"]
    missing = [n for n in apt_packages() if n not in installed]
    if missing:
        print(f"check_installs: APT_PACKAGES not installed: {' '.join(missing)} (run make setup)")
        return 1
    prover = Prover(dependency_closure([*apt_packages(), *essential, *BOOTSTRAP], installed))
    print(f"check_installs: {len(prover.closure)} Debian packages in the closure of APT_PACKAGES "
          f"(+ Essential, {', '.join(BOOTSTRAP)})")
    results: Dict[Tuple[str, str, str], Tuple[bool, str, List[str]]] = {}
    for use in scan_repo():
        key = (use.kind, use.name, use.extra)
        if re.match(r"^[A-Z_]+(\.\w+)?$", use.extra or use.name) and use.kind != "module":
            continue  # a placeholder in the docs: NAME.test, PKG
        if key in results:
            results[key][2].append(use.where)
            continue
        if use.name in OPTIONAL or use.extra in OPTIONAL:
            ok, why = True, "optional: " + OPTIONAL.get(use.name, OPTIONAL.get(use.extra, ""))
        elif use.kind == "program":
            ok, why = prover.program(use.name)
        elif use.kind == "module":
            ok, why = prover.module(use.name, use.where)
        else:
            ok, why = prover.ros(use)
        results[key] = (ok, why, [use.where])
    failed = 0
    for (kind, name, extra), (ok, why, where) in sorted(results.items()):
        label = f"{kind} {name}" + (f" {extra}" if extra else "")
        if not ok:
            failed += 1
        if not ok or args.verbose:
            more = f" (+{len(where) - 1} more)" if len(where) > 1 else ""
            print(f"{'ok  ' if ok else 'FAIL'} {label}: {why} [{where[0]}{more}]")
    print(f"check_installs: {len(results) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
