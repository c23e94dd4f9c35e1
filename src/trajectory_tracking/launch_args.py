"""Launch-file arguments: which are declared, which an include forwards, which a command line sets.

``roslaunch pkg file.launch name:=value`` silently ignores a ``name`` the file does not declare
(a typo such as ``bag_dri:=x`` runs with the default). roslaunch does refuse an argument that an
``<include>`` passes and the included file does not declare, but only when the include is
evaluated (an ``<include if="$(arg record)">`` is checked only with ``record:=true``).

This module (pure: XML and strings) gives both checks without running anything:

- :func:`unknown_cli_args`: the ``name:=value`` arguments of a command line that the top-level
  file does not declare, each with a suggestion (a close name, or the included file that declares
  it without the top-level one forwarding it);
- :func:`include_errors`: every ``<include>`` of a file (conditional ones too) passing an argument
  the included file does not declare, recursively;
- :func:`value_errors`: a ``controller:=NAME`` that the controller registry does not know (one
  line naming the registered ones, :mod:`trajectory_tracking.controllers.registry`).

``scripts/check_launch_args`` uses them: as a node of every user-facing launch file it reads
the command line of the ``roslaunch`` that started it and ends the launch on an unknown argument
(:mod:`trajectory_tracking.cli.check_launch_args`); by hand it checks a command line statically.
"""

from __future__ import annotations

import difflib
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Dict, Iterator, List, Match, Optional, Sequence, Tuple

PACKAGE = "trajectory_tracking"
"""The package whose ``$(find ...)`` the include paths use."""

LAUNCH_SUFFIXES = (".launch", ".test", ".xml")

_FIND = re.compile(r"\$\(find\s+([A-Za-z0-9_]+)\)")
_DIRNAME = re.compile(r"\$\(dirname\)")


@dataclass(frozen=True)
class ArgDecl:
    """One ``<arg>`` of a launch file.

    Attributes:
        name: the argument's name.
        default: its ``default`` attribute (``None``: none).
        value: its ``value`` attribute (``None``: none); an argument with a value is a constant
            of the file, not settable from outside.
        doc: its ``doc`` attribute (may be empty).
    """

    name: str
    default: Optional[str] = None
    value: Optional[str] = None
    doc: str = ""

    @property
    def settable(self) -> bool:
        """Whether a command line or an include can set it (no ``value``)."""
        return self.value is None


@dataclass(frozen=True)
class Include:
    """One ``<include>``: the file expression, its condition and the arguments it passes."""

    file: str
    condition: str
    args: Tuple[str, ...]


def _parse(path: str) -> ET.Element:
    return ET.parse(path).getroot()


def _walk(elem: ET.Element, inside_include: bool = False) -> Iterator[Tuple[ET.Element, bool]]:
    """Every element with whether it is inside an ``<include>`` (whose args are passed, not declared)."""
    for child in elem:
        yield child, inside_include
        yield from _walk(child, inside_include or child.tag == "include")


def declared_args(path: str) -> Dict[str, ArgDecl]:
    """The arguments a launch file declares (``<arg>`` outside any ``<include>``), by name."""
    out: Dict[str, ArgDecl] = {}
    for elem, inside in _walk(_parse(path)):
        if elem.tag == "arg" and not inside and elem.get("name"):
            name = elem.get("name", "")
            out[name] = ArgDecl(name, elem.get("default"), elem.get("value"), elem.get("doc", ""))
    return out


def includes(path: str) -> List[Include]:
    """The ``<include>`` elements of a launch file, conditional ones too, in order."""
    out = []
    for elem, _inside in _walk(_parse(path)):
        if elem.tag == "include":
            cond = " ".join(f'{k}="{elem.get(k)}"' for k in ("if", "unless") if elem.get(k) is not None)
            args = tuple(a.get("name", "") for a in elem if a.tag == "arg")
            out.append(Include(elem.get("file", ""), cond, args))
    return out


def resolve_file(expr: str, including: str, package_dirs: Dict[str, str]) -> Optional[str]:
    """The path an include's ``file`` names: ``$(find pkg)`` from ``package_dirs``, ``$(dirname)``.

    Returns:
        The path, or ``None`` when it uses another substitution or an unknown package.
    """
    def find(m: Match[str]) -> str:
        return package_dirs.get(m.group(1), "\0")

    s = _FIND.sub(find, expr)
    s = _DIRNAME.sub(os.path.dirname(os.path.abspath(including)).replace("\\", "/"), s)
    if "\0" in s or "$(" in s:
        return None
    return s if os.path.isabs(s) else os.path.join(os.path.dirname(including), s)


def include_errors(path: str, package_dirs: Dict[str, str], _seen: Optional[set] = None) -> List[str]:
    """Every argument an ``<include>`` of ``path`` (recursively) passes that its file does not declare.

    Args:
        path: a launch file.
        package_dirs: package name -> its directory, for ``$(find ...)``.

    Returns:
        One line per problem: ``"file: <include file=...> passes undeclared arg(s) [...]"``, and a
        line for an included file that does not exist.
    """
    seen = set() if _seen is None else _seen
    real = os.path.realpath(path)
    if real in seen:
        return []
    seen.add(real)
    errors = []
    for inc in includes(path):
        target = resolve_file(inc.file, path, package_dirs)
        if target is None:
            continue
        if not os.path.isfile(target):
            errors.append(f"{path}: <include file=\"{inc.file}\"> names a missing file {target}")
            continue
        decl = declared_args(target)
        bad = sorted(a for a in inc.args if a not in decl or not decl[a].settable)
        if bad:
            cond = " " + inc.condition if inc.condition else ""
            errors.append(f"{path}: <include file=\"{inc.file}\"{cond}> passes {bad}, which "
                          f"{os.path.basename(target)} does not declare (or fixes)")
        errors.extend(include_errors(target, package_dirs, seen))
    return errors


def cli_args(argv: Sequence[str]) -> Dict[str, str]:
    """The ``name:=value`` arguments of a roslaunch command line, as roslaunch reads them.

    ``_name:=value`` (a private parameter) and ``__name:=value`` (remapping specials) are left
    out, as roslaunch's own argument reading does for launch arguments.
    """
    out: Dict[str, str] = {}
    for a in argv:
        if ":=" not in a:
            continue
        name, _, value = a.partition(":=")
        name = name.strip()
        if name and not name.startswith("_"):
            out[name] = value
    return out


def _declared_below(path: str, name: str, package_dirs: Dict[str, str],
                    seen: Optional[set] = None) -> List[str]:
    """The files included (recursively) by ``path`` that declare ``name``."""
    seen = set() if seen is None else seen
    out: List[str] = []
    for inc in includes(path):
        target = resolve_file(inc.file, path, package_dirs)
        if target is None or not os.path.isfile(target) or os.path.realpath(target) in seen:
            continue
        seen.add(os.path.realpath(target))
        decl = declared_args(target).get(name)
        if decl is not None and decl.settable:
            out.append(os.path.basename(target))
        out.extend(_declared_below(target, name, package_dirs, seen))
    return out


def unknown_cli_args(paths: Sequence[str], argv: Sequence[str],
                     package_dirs: Dict[str, str]) -> List[Tuple[str, str]]:
    """The command line's ``name:=value`` arguments that no top-level file of ``paths`` declares.

    Args:
        paths: the launch files the command line names (roslaunch gives every one the arguments).
        argv: the command line.
        package_dirs: package name -> directory (for the hint of an argument declared deeper).

    Returns:
        ``(name, hint)`` per unknown argument, in command-line order; ``hint`` suggests a close
        declared name or names the included file that declares it (may be empty).
    """
    decls: Dict[str, ArgDecl] = {}
    for p in paths:
        decls.update(declared_args(p))
    settable = sorted(n for n, d in decls.items() if d.settable)
    out = []
    for name in cli_args(argv):
        if name in decls and decls[name].settable:
            continue
        if name in decls:
            out.append((name, f"{name} is fixed by the file (value=), not an argument to set"))
            continue
        if name == "mode" and "controller" in settable:
            from trajectory_tracking.controllers import registry

            out.append((name, f"mode was renamed to controller ({registry.old_mode_hint()})"))
            continue
        close = difflib.get_close_matches(name, settable, n=3, cutoff=0.6)
        below = sorted({f for p in paths for f in _declared_below(p, name, package_dirs)})
        hint = []
        if close:
            hint.append("did you mean " + " or ".join(close) + "?")
        if below:
            tops = ", ".join(os.path.basename(p) for p in paths)
            hint.append(f"declared by {', '.join(below)}, which {tops} does not forward")
        out.append((name, "; ".join(hint)))
    return out


def named_launch_files(argv: Sequence[str]) -> List[Tuple[Optional[str], str]]:
    """The launch files a roslaunch/rostest command line names, as ``(package or None, file)``.

    ``roslaunch pkg file.launch`` gives ``("pkg", "file.launch")``; ``roslaunch path/f.launch``
    gives ``(None, "path/f.launch")``. Options and ``:=`` arguments are skipped.
    """
    words = [a for a in argv if ":=" not in a]
    progs = [i for i, w in enumerate(words[:3]) if os.path.basename(w) in ("roslaunch", "rostest")]
    start = progs[-1] + 1 if progs else 1  # after the program (python3 /usr/bin/roslaunch ...)
    out: List[Tuple[Optional[str], str]] = []
    for i, w in enumerate(words):
        if i < start:
            continue
        if w.startswith("-") or not w.endswith(LAUNCH_SUFFIXES):
            continue
        prev = words[i - 1] if i > start else ""
        if "/" not in w and prev and not prev.startswith("-") and "/" not in prev \
                and not prev.endswith(LAUNCH_SUFFIXES) and re.fullmatch(r"[A-Za-z0-9_]+", prev):
            out.append((prev, w))
        else:
            out.append((None, w))
    return out


def names_file(argv: Sequence[str], path: str, cwd: str, package: str = PACKAGE) -> bool:
    """Whether a command line (run in ``cwd``) names the launch file ``path`` as a top-level file.

    ``pkg file`` matches by package name and base name (roslaunch finds the file anywhere in the
    package); a path matches by its real path.
    """
    real = os.path.realpath(path)
    base = os.path.basename(path)
    for pkg, f in named_launch_files(argv):
        if pkg is not None:
            if pkg == package and f == base:
                return True
        elif os.path.realpath(os.path.join(cwd, f)) == real:
            return True
    return False


def value_errors(argv: Sequence[str]) -> List[str]:
    """The command line's argument values that are wrong whatever the file: an unknown controller.

    Returns:
        One line per bad value, e.g. ``controller:=pid: unknown controller; one of open_loop, ...``.
    """
    from trajectory_tracking.controllers import registry

    name = cli_args(argv).get("controller")
    if name is None or name in registry.NAMES:
        return []
    return [f"controller:={name}: unknown controller; one of {', '.join(registry.NAMES)}"]


def format_unknown(path: str, unknown: List[Tuple[str, str]], argv: Sequence[str]) -> str:
    """The error message of unknown arguments (one line each)."""
    given = cli_args(argv)
    lines = [f"{os.path.basename(path)}: unknown argument{'s' if len(unknown) > 1 else ''} "
             "(roslaunch would ignore them silently):"]
    for name, hint in unknown:
        lines.append(f"  {name}:={given.get(name, '')}" + (f"  ({hint})" if hint else ""))
    lines.append(f"  the arguments of {os.path.basename(path)}: roslaunch --ros-args {PACKAGE} "
                 f"{os.path.basename(path)}")
    return "\n".join(lines)
