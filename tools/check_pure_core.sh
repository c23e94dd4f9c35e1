#!/usr/bin/env bash
# The core must import with no ROS on the path: run it with the pyenv/system-less interpreter
# isolated from dist-packages (python -S -I drops site packages, then we add numpy only).
set -eu
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bad=$(grep -rlE '^\s*(import|from)\s+(rospy|rosbag|roslib|genpy|geometry_msgs|nav_msgs|std_msgs)\b' \
  "$root/src/trajectory_tracking" --include='*.py' | grep -v '/nodes/' || true)
if [ -n "$bad" ]; then echo "ROS imports in the pure core: $bad"; exit 1; fi
python3 - "$root/src" <<'PY'
import importlib, pkgutil, sys
sys.path.insert(0, sys.argv[1])
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {"rospy", "rosbag", "roslib", "genpy", "geometry_msgs", "nav_msgs", "std_msgs"}:
            raise ImportError(f"pure core imported ROS module {name}")
sys.meta_path.insert(0, Block())
import trajectory_tracking as tt
# Only the modules in src/ (the package's path also extends to the devel space's generated msg/cfg).
src_pkg = sys.argv[1] + "/trajectory_tracking"
mods = [m.name for m in pkgutil.walk_packages([src_pkg], "trajectory_tracking.") if ".nodes" not in m.name]
for m in mods:
    importlib.import_module(m)
print(f"pure core: {len(mods)} modules import without ROS")
PY
