"""``check_launch_args``: an unknown ``name:=value`` given to a launch file is an error, not silence.

Two uses (no ROS master needed, no rospy):

As a node of a launch file (every user-facing one of the package has it, required)::

    <node pkg="trajectory_tracking" type="check_launch_args" name="check_args_sim" required="true"
          args="--node $(dirname)/sim.launch"/>

It reads the command line of the ``roslaunch`` (or ``rostest``) process that started it
(``/proc/<parent>/cmdline``). When that command line names this launch file as the top-level
one and passes an argument the file does not declare, it prints which (with a close name or the
included file that declares it) and exits 2: the node is required, so roslaunch shuts the whole
launch down at once. Otherwise (all declared, or the file is included by another) it waits,
doing nothing, until roslaunch stops it. A parent that is not on this machine's ``/proc`` (not
Linux) makes it wait without checking.

By hand, a static check of a command line (exit 1 on an unknown argument or an include passing an
undeclared one; 0 and one line otherwise)::

    check_launch_args trajectory_tracking sim.launch bag_dri:=/tmp/x
    check_launch_args launch/sim.launch record:=true
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from typing import Dict, List, Optional, Sequence

from trajectory_tracking.launch_args import (
    PACKAGE,
    format_unknown,
    include_errors,
    named_launch_files,
    names_file,
    unknown_cli_args,
    value_errors,
)

EXIT_UNKNOWN_NODE = 2
"""Exit status of the node on an unknown argument (the launch then ends: the node is required)."""


def package_dir(start: str) -> Optional[str]:
    """The directory holding ``package.xml`` at or above ``start`` (a file or directory), or None."""
    d = os.path.dirname(os.path.abspath(start)) if os.path.isfile(start) else os.path.abspath(start)
    while True:
        if os.path.isfile(os.path.join(d, "package.xml")):
            return d
        parent = os.path.dirname(d)
        if parent == d:
            return None
        d = parent


def package_dirs() -> Dict[str, str]:
    """This package's directory: the source checkout above this module, else rospkg's answer."""
    root = package_dir(os.path.dirname(os.path.abspath(__file__)))
    if root is not None:
        with open(os.path.join(root, "package.xml"), encoding="utf-8") as f:
            if f"<name>{PACKAGE}</name>" not in f.read():
                root = None
    if root is None:
        try:
            import rospkg  # the install space: no package.xml above the module

            root = rospkg.RosPack().get_path(PACKAGE)
        except Exception:
            return {}
    return {PACKAGE: root}


def _find_in_package(pkg_dir: str, name: str) -> Optional[str]:
    for root, dirs, files in os.walk(pkg_dir):
        dirs[:] = sorted(x for x in dirs if not x.startswith(".") and x not in ("build", "devel", "out"))
        if name in files:
            return os.path.join(root, name)
    return None


def _resolve(argv: Sequence[str], cwd: str, dirs: Dict[str, str]) -> List[str]:
    """The launch files of a command line that can be found here (this package's or paths)."""
    out = []
    for pkg, f in named_launch_files(argv):
        if pkg is None:
            p = os.path.join(cwd, f)
            if os.path.isfile(p):
                out.append(p)
        elif pkg in dirs:
            found = _find_in_package(dirs[pkg], f)
            if found is not None:
                out.append(found)
    return out


def parent_command_line() -> Optional[List[str]]:
    """The parent process' argv and working directory (Linux ``/proc``), or None."""
    ppid = os.getppid()
    try:
        with open(f"/proc/{ppid}/cmdline", "rb") as f:
            raw = f.read()
        cwd = os.readlink(f"/proc/{ppid}/cwd")
    except OSError:
        return None
    return [cwd] + [a.decode("utf-8", "replace") for a in raw.split(b"\0") if a]


def _wait_for_stop() -> int:
    """Do nothing until SIGINT / SIGTERM (roslaunch's shutdown); then exit 0."""
    def stop(_sig: int, _frame: object) -> None:
        raise SystemExit(0)

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    while True:
        signal.pause()


def node_check(path: str) -> int:
    """The node: check the parent roslaunch's command line against ``path``; exit or wait."""
    parent = parent_command_line()
    pkg_dir = package_dir(path)
    dirs = {PACKAGE: pkg_dir} if pkg_dir else {}
    if parent is not None:
        cwd, argv = parent[0], parent[1:]
        if names_file(argv, path, cwd):
            paths = _resolve(argv, cwd, dirs) or [path]
            unknown = unknown_cli_args(paths, argv, dirs)
            bad = value_errors(argv)
            if unknown:
                sys.stderr.write(format_unknown(path, unknown, argv) + "\n")
            for line in bad:
                sys.stderr.write(f"{os.path.basename(path)}: {line}\n")
            if unknown or bad:
                sys.stderr.flush()
                return EXIT_UNKNOWN_NODE
    return _wait_for_stop()


def static_check(argv: Sequence[str], cwd: str) -> int:
    """By hand: the launch files and ``name:=value`` of ``argv``, checked without running anything."""
    dirs = package_dirs()
    argv = ["roslaunch", *argv]  # read as roslaunch's own command line
    paths = _resolve(argv, cwd, dirs)
    if not paths:
        sys.stderr.write(f"check_launch_args: no launch file found in {' '.join(argv[1:])!r}\n")
        return 2
    errors = [e for p in paths for e in include_errors(p, dirs)]
    unknown = unknown_cli_args(paths, argv, dirs)
    errors += value_errors(argv)
    for e in errors:
        sys.stderr.write(e + "\n")
    if unknown:
        sys.stderr.write(format_unknown(paths[0], unknown, argv) + "\n")
    if errors or unknown:
        return 1
    print(f"check_launch_args: {', '.join(os.path.basename(p) for p in paths)}: every argument is declared")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``scripts/check_launch_args``."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "--node":
        if len(args) < 2:
            sys.stderr.write("check_launch_args --node LAUNCH_FILE\n")
            return 2
        return node_check(args[1])
    if not args or args[0] in ("-h", "--help"):
        parser = argparse.ArgumentParser(prog="check_launch_args", description=__doc__,
                                         formatter_class=argparse.RawDescriptionHelpFormatter)
        parser.print_help()
        return 0 if args else 2
    return static_check(args, os.getcwd())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
