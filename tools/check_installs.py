#!/usr/bin/env python3
"""Every program and Python package that the project calls must be installed by ``make setup``.

Scans test/ tools/ bench/ scripts/ src/ .ci/ the Makefile, the launch and rostest files and the
docs (README.md, docs/*.md: ``bash`` blocks and inline commands) for

- programs called: subprocess argument lists, ``shutil.which(NAME)`` (and helpers around it),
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
The scanners live in install_scan.py (re-exported here); this file proves each use.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Set, Tuple

from install_scan import (  # beside this file (a script's folder is on sys.path)
    Use,
    command_words,
    scan_launch,
    scan_markdown,
    scan_python,
    scan_repo,
    scan_shell,
    unquote_shell,
)

# the scanners are re-exported (their home is install_scan.py); the rest is this file's own
__all__ = [
    "Prover",
    "Use",
    "apt_packages",
    "command_words",
    "dependency_closure",
    "main",
    "package_files",
    "parse_status",
    "scan_launch",
    "scan_markdown",
    "scan_python",
    "scan_repo",
    "scan_shell",
    "unquote_shell",
]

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
