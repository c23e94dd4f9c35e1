"""Parameter strictness of the nodes: unknown names, strings for numbers, far gains, bad topics.

rospy's parameter server is replaced by a dict and its log by a list (no master).
"""

from __future__ import annotations

import pytest

rospy = pytest.importorskip("rospy")
pytestmark = pytest.mark.ros

from trajectory_tracking.errors import ParameterError  # noqa: E402
from trajectory_tracking.executor import ExecutorParams  # noqa: E402
from trajectory_tracking.model import RobotLimits  # noqa: E402
from trajectory_tracking.nodes import common  # noqa: E402
from trajectory_tracking.params import NODES, Param  # noqa: E402

NODE = "/executor"


@pytest.fixture
def server(monkeypatch):
    """A fake parameter server (private names as ``~name``) and a list of the warnings logged."""
    store = {}
    warnings = []

    def full(n):
        return NODE + "/" + n[1:] if n.startswith("~") else n

    monkeypatch.setattr(common.rospy, "has_param", lambda n: full(n) in store)
    monkeypatch.setattr(common.rospy, "get_param", lambda n, d=None: store.get(full(n), d))
    monkeypatch.setattr(common.rospy, "get_param_names", lambda: sorted(store))
    monkeypatch.setattr(common.rospy, "get_name", lambda: NODE)
    monkeypatch.setattr(common.rospy, "logwarn", lambda fmt, *a: warnings.append(fmt % a if a else fmt))
    return store, warnings


def test_an_unknown_private_parameter_is_warned_with_the_closest_known_name(server):
    store, warnings = server
    store[NODE + "/pose_timout_s"] = 0.2  # the typo
    store[NODE + "/rate_hz"] = 120.0  # known
    store["/robot_sim/pose_timout_s"] = 1.0  # another node's: not ours
    store[NODE + "/zzzz_qqq"] = 1  # nothing close
    unknown = common.check_unknown_params(NODES["executor"])
    assert unknown == ["pose_timout_s", "zzzz_qqq"]
    assert any("~pose_timout_s: unknown parameter" in w and "did you mean pose_timeout_s?" in w
               for w in warnings), warnings
    assert any("~zzzz_qqq" in w and "known:" in w for w in warnings)


def test_every_declared_name_is_known(server):
    store, warnings = server
    for node, decls in NODES.items():
        store.clear()
        for d in decls:
            store[NODE + "/" + d.name] = d.default
        assert common.check_unknown_params(decls) == [], node
    assert warnings == []


@pytest.mark.parametrize("value", ["2.5", "1e3", "0"])
def test_a_numeric_string_is_refused_where_a_number_is_expected(server, value):
    store, _ = server
    k = Param("k", None, float, "1/s", minimum=0.0, exclusive_minimum=True)
    store[NODE + "/k"] = value
    with pytest.raises(ParameterError, match=r"^~k: must be a number"):
        common.get_param(k)
    rate = Param("rate_hz", 10.0, float, "Hz", minimum=0.0, exclusive_minimum=True)
    store[NODE + "/rate_hz"] = value
    with pytest.raises(ParameterError, match=r"^~rate_hz: must be a number"):
        common.get_param(rate)
    # the executor's control parameters (validated together) refuse it too, never convert it
    with pytest.raises(ParameterError, match=r"^k: must be a number"):
        ExecutorParams.from_mapping({"k": value})
    with pytest.raises(ParameterError, match=r"^pose_timeout_s: must be a number"):
        ExecutorParams.from_mapping({"pose_timeout_s": value})


@pytest.mark.parametrize("factor,warned", [(1e6 / 0.0586, True), (150.0, True), (50.0, False),
                                           (1 / 50.0, False), (1 / 150.0, True)])
def test_a_gain_far_from_what_the_defaults_tune_is_warned(server, factor, warned):
    _, warnings = server
    limits = RobotLimits(0.22, 2.84, 0.0476)
    v_r = 0.07
    from trajectory_tracking.control import tune_gains

    _, m0 = tune_gains(limits, v_r, margin=0.9)
    m = m0 * factor
    k, _ = tune_gains(limits, v_r, m=m, margin=0.9)  # m set: k follows from (2.18)
    names = common.warn_gains(k, m, limits, v_r, 0.9, factor=100.0)
    assert bool(names) is warned, (factor, names, warnings)
    if warned:
        assert set(names) == {"k", "m"}  # m k is fixed by (2.18): both are far
        assert any("times its default" in w for w in warnings)


def test_the_defaults_tune_nothing_far(server):
    _, warnings = server
    limits = RobotLimits(0.22, 2.84, 0.0476)
    from trajectory_tracking.control import tune_gains

    k0, m0 = tune_gains(limits, 0.07, margin=0.9)
    assert common.warn_gains(k0, m0, limits, 0.07, 0.9) == [] and warnings == []


@pytest.mark.parametrize("name,value,ok", [
    ("zb_topic", "link/zb/pose", True), ("zb_topic", "/vrpn_client_node/zb/pose", True),
    ("zb_topic", "~pose", True), ("zb_topic", "link zb", False), ("zb_topic", "a//b", False),
    ("zb_topic", "1abc", False), ("zb_topic", "pose/", False), ("topic_prefix", "/vrpn client", False),
    ("base_body", "z b", False), ("frame_id", "not a topic", True),
])
def test_an_illegal_topic_name_is_refused_at_start(server, name, value, ok):
    store, _ = server
    decl = Param(name, "x", str)
    store[NODE + "/" + name] = value
    if ok:
        assert common.get_param(decl) == value
    else:
        with pytest.raises(ParameterError, match=rf"^~{name}: not a legal ROS topic name"):
            common.get_param(decl)


def test_a_node_that_cannot_start_exits_non_zero(monkeypatch, server):
    monkeypatch.setattr(common.rospy, "init_node", lambda *a, **k: None)
    fatals = []
    monkeypatch.setattr(common.rospy, "logfatal", lambda fmt, *a: fatals.append(fmt % a))

    def bad_param():
        raise ParameterError("~rate_hz: must be > 0, got -1")

    def bad_topic():
        raise ValueError("topic name is not legal")

    def interrupted():
        raise rospy.ROSInterruptException("shutdown")

    assert common.run_node("x", bad_param) == common.EXIT_BAD_PARAMETER
    assert common.run_node("x", bad_topic) == common.EXIT_BAD_PARAMETER
    assert common.run_node("x", interrupted) == 0
    assert common.run_node("x", lambda: None, declarations=NODES["link"]) == 0
    assert len(fatals) == 2 and "cannot start: ValueError" in fatals[1]
