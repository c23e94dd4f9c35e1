"""Recording: a bag recorded with ROS_HOME=X lies under X, and it holds the whole TF tree.

One real run (roslaunch sim.launch record:=true on a 4 s trajectory, its own master on a free
port, ROS_HOME a temporary folder). Then, from the bag alone: the bag and the executor's run
outputs are under $ROS_HOME/trajectory_tracking (nothing under ~/.ros); /tf_static and /tf are
recorded; a tf2 buffer fed with the bag's transforms (what a replay's listener gets) resolves
world -> odom -> base_footprint -> base_link and world -> zb, world -> zc in the middle of the run.
"""
import os
import shutil
import time
from pathlib import Path

import pytest
from launch_util import finish_launch, start_sim_launch  # test/unit/launch_util.py

pytestmark = pytest.mark.skipif(
    shutil.which("roslaunch") is None or "ROS_PACKAGE_PATH" not in os.environ,
    reason="roslaunch and a sourced workspace (./rosenv) are needed")

DEADLINE_S = 150.0
"""The whole run (startup on a loaded 2-core host, 4 s of trajectory, shutdown) ends within this."""
CHAIN = [("world", "odom"), ("odom", "base_footprint"), ("base_footprint", "base_link")]
STATIC = {("world", "odom"), ("base_footprint", "base_link")}
MOVING = {("odom", "base_footprint"), ("world", "zb"), ("world", "zc")}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rec")
    ros_home = tmp / "x"
    traj = tmp / "line.csv"
    traj.write_text("t,x,y\n" + "".join(f"{0.02 * i:.2f},{0.5 + 0.001 * i:.4f},0.0\n" for i in range(201)))
    env = dict(os.environ, ROS_HOME=str(ros_home))
    before = set((Path.home() / ".ros" / "trajectory_tracking").glob("run_*.bag*"))
    t0 = time.monotonic()
    out = finish_launch(start_sim_launch(str(traj), env, []), DEADLINE_S)
    print(f"MEASURED recording run: {time.monotonic() - t0:.1f} s")
    after = set((Path.home() / ".ros" / "trajectory_tracking").glob("run_*.bag*"))
    return ros_home, out, after - before


def test_the_bag_and_the_run_outputs_lie_under_ros_home(recorded):
    ros_home, out, new_in_home = recorded
    bags = sorted((ros_home / "trajectory_tracking").glob("run_*.bag"))
    assert len(bags) == 1, f"bags under {ros_home}: {bags}\n{out[-2000:]}"
    assert not list((ros_home / "trajectory_tracking").glob("*.active")), "the recorder did not close the bag"
    assert f"record: writing {bags[0]}" in out
    assert (ros_home / "trajectory_tracking" / "summary.json").is_file(), "the executor's outputs"
    assert not new_in_home, f"written under ~/.ros despite ROS_HOME: {new_in_home}"


def test_the_bag_holds_the_whole_tf_tree(recorded):
    import rosbag
    import rospy
    import tf2_ros

    ros_home, _out, _ = recorded
    bag_path = next((ros_home / "trajectory_tracking").glob("run_*.bag"))
    static, moving = [], []
    with rosbag.Bag(str(bag_path)) as bag:
        for topic, msg, _t in bag.read_messages(topics=["/tf", "/tf_static"]):
            (static if topic == "/tf_static" else moving).extend(msg.transforms)
    assert {(t.header.frame_id, t.child_frame_id) for t in static} == STATIC
    assert {(t.header.frame_id, t.child_frame_id) for t in moving} == MOVING
    # what a replay's listener builds: one buffer, the static edges as static
    buf = tf2_ros.BufferCore(rospy.Duration(3600.0))
    for t in static:
        buf.set_transform_static(t, "bag")
    for t in moving:
        buf.set_transform(t, "bag")
    stamps = sorted(t.header.stamp for t in moving if t.child_frame_id == "zb")
    mid = stamps[len(stamps) // 2]
    for parent, child in [*CHAIN, ("world", "base_link"), ("world", "zb"), ("world", "zc")]:
        assert buf.can_transform_core(parent, child, mid)[0], f"{parent} -> {child} at the middle of the bag"
    z = buf.lookup_transform_core("base_footprint", "base_link", mid).transform.translation
    assert (z.x, z.y, round(z.z, 9)) == (0.0, 0.0, 0.01)
    print(f"MEASURED bag TF: {len(static)} static, {len(moving)} moving transforms; "
          f"world -> zb updated {len(stamps)} times")
