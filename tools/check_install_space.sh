#!/usr/bin/env bash
# The catkin install space works: `catkin_make install` of the package (a copy of the working
# tree's package files, in a scratch workspace), then, in a shell that sources ONLY
# install/setup.bash: the package resolves into install/share, every scripts/ program is an
# installed executable that rosrun finds and runs (--help), the Python package imports from the
# install space, and roslaunch-check passes on every installed launch file (nodes and
# $(find ...) config files resolve; hardware.launch with vrpn:=false: vrpn_client_ros is not
# packaged for Debian). ~30-60 s. Run inside ./rosenv (`make install-space`; a step of make test).
# Closing line: "install space: N passed, N failed".
set -u
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
ws="$(mktemp -d /tmp/tt_install_ws.XXXXXX)"
trap 'rm -rf "$ws"' EXIT
pkg="$ws/src/trajectory_tracking"
mkdir -p "$pkg"
cp -r "$root"/{CMakeLists.txt,package.xml,setup.py,src,scripts,config,launch,rviz,trajectories,msg,cfg} "$pkg"/
find "$pkg" -name __pycache__ -prune -exec rm -rf {} +
t0=$(date +%s)
if ! (cd "$ws" && env -u CMAKE_PREFIX_PATH bash -c '. /opt/ros/noetic/setup.bash 2>/dev/null;
      catkin_make -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCATKIN_ENABLE_TESTING=OFF install' \
      > "$ws/build.log" 2>&1); then
  tail -30 "$ws/build.log"
  echo "install space: 0 passed, 1 failed (catkin_make install)"
  exit 1
fi
echo "catkin_make install: $(( $(date +%s) - t0 )) s"

# one Python for most checks (fast): rosrun finds each installed program; each imports its main
# from the install space; roslaunch-check (roslaunch.rlutil.check_roslaunch) on every installed
# launch file; every $(find trajectory_tracking)/... file they name is installed
cat > "$ws/check.py" <<'PY'
import glob, importlib, os, re, sys
from roslib.packages import find_node
import roslaunch.rlutil
inst, share = sys.argv[1], sys.argv[2]
ok = bad = 0
def check(cond, what):
    global ok, bad
    if cond:
        ok += 1
    else:
        bad += 1
        print("FAIL:", what)
progs = sorted(glob.glob(os.path.join(inst, "lib", "trajectory_tracking", "*")))
check(len(progs) >= 13, f"only {len(progs)} installed programs")
for prog in progs:
    name = os.path.basename(prog)
    found = find_node("trajectory_tracking", name)
    check(found == [prog] and os.access(prog, os.X_OK), f"rosrun trajectory_tracking {name} -> {found}")
    for mod in re.findall(r"trajectory_tracking\.(?:nodes|cli)\.\w+", open(prog).read()):
        m = importlib.import_module(mod)
        check(m.__file__.startswith(inst) and callable(getattr(m, "main", None) or getattr(m, "main_import", None)),
              f"{name}: {mod} from {m.__file__}")
launches = sorted(glob.glob(os.path.join(share, "launch", "**", "*.launch"), recursive=True))
check(len(launches) >= 10, f"only {len(launches)} installed launch files")
for f in launches:
    extra = ["vrpn:=false"] if os.path.basename(f) == "hardware.launch" else []
    sys.argv = ["roslaunch-check", f, *extra]
    err = roslaunch.rlutil.check_roslaunch(f, ignore_unset_args=True)  # replay.launch: bag:= is the user's
    check(not err, f"roslaunch-check {f} {' '.join(extra)}: {err}")
    # a path with an argument in it (rviz/$(arg rviz_config).rviz): some installed file must match it
    for ref in set(re.findall(r"\$\(find trajectory_tracking\)/((?:[^\"<\s$]|\$\(arg [^)]*\))+)", open(f).read())):
        pattern = re.sub(r"\$\(arg [^)]*\)", "*", ref)
        check(bool(glob.glob(os.path.join(share, pattern))), f"{f}: {ref} is not installed")
print(f"RESULT {ok} {bad}")
PY
cat > "$ws/check.sh" <<'SH'
pass=0; fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*"; }
source "$INSTALL/setup.bash"
share="$(rospack find trajectory_tracking 2>/dev/null)"
[ "$share" = "$INSTALL/share/trajectory_tracking" ] && ok || bad "rospack find: $share"
out=$(python3 "$CHECK_PY" "$INSTALL" "$share" 2>&1)
echo "$out" | grep -v "^RESULT"
read -r _ p f <<< "$(echo "$out" | grep "^RESULT")"
pass=$((pass + ${p:-0})); fail=$((fail + ${f:-1}))
for name in simulate report; do  # two programs really run from the install space
  timeout 60 rosrun trajectory_tracking "$name" --help >/dev/null 2>&1 && ok || bad "rosrun trajectory_tracking $name --help"
done
echo "install space: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
SH
# a clean shell: only the install space (and the venv's PyPI packages, as ./rosenv gives them)
env -i HOME="$HOME" LANG=C.UTF-8 PATH="$root/.venv/bin:/usr/sbin:/usr/bin:/sbin:/bin" ROS_HOME="$ws/ros" \
  INSTALL="$ws/install" CHECK_PY="$ws/check.py" MPLBACKEND=Agg bash --noprofile --norc "$ws/check.sh"
