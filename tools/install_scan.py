"""The scanners of tools/check_installs.py: what the repository calls and imports.

Finds the programs called (subprocess argument lists, ``shutil.which(NAME)`` and helpers around
it, shell command words, documented commands), the ROS nodes and launch/test files used
(``rosrun PKG NODE``, ``roslaunch PKG FILE``, ``<node pkg= type=>``) and the top-level Python
modules imported, in the code, scripts, launch files, Makefile and docs; each as a :class:`Use`
naming where. Pure text scanning: no dpkg, no apt (check_installs.py proves each use).
"""

from __future__ import annotations

import ast
import re
import shlex
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Dict, Iterator, List, Optional, Set

ROOT = Path(__file__).resolve().parents[1]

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
    r"^(ros\w+|rqt\w*|catkin\w*|roswtf|rviz|xdotool|Xvfb|xvfb-run|"
    r"apt-get|pip3?|python3|make|mmdebstrap)$"
)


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
