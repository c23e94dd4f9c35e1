"""The planner's robot discovery and cycling (pure)."""

from trajectory_tracking.planner_robots import next_robot, robots_in_graph


def test_robots_are_the_namespaces_with_an_executor_status():
    topics = ["/tb3_1/executor/status", "/tb3_0/executor/status", "/tb3_0/cmd_vel", "/executor/status",
              "/tb3_10/executor/status", "/tb3_2/executor/status", "/a/b/executor/status",
              "/tb3_2/executor/status_extra", "/rosout"]
    assert robots_in_graph(topics) == ("tb3_0", "tb3_1", "tb3_2", "tb3_10")


def test_a_single_robot_graph_has_no_robot():
    assert robots_in_graph(["/executor/status", "/cmd_vel"]) == ()
    ns, msg = next_robot("", ())
    assert ns is None and "one robot" in msg


def test_cycling_visits_every_robot_once_and_wraps():
    robots = ("tb3_0", "tb3_1", "tb3_2")
    seen, cur = [], "tb3_1"
    for _ in robots:
        cur, msg = next_robot(cur, robots)
        assert cur is not None and cur in msg
        seen.append(cur)
    assert seen == ["tb3_2", "tb3_0", "tb3_1"]


def test_the_only_robot_stays():
    ns, msg = next_robot("tb3_0", ("tb3_0",))
    assert ns is None and "one robot" in msg and "tb3_0" in msg


def test_a_current_robot_gone_goes_to_the_next_one_present():
    assert next_robot("tb3_1", ("tb3_0", "tb3_2"))[0] == "tb3_2"
    assert next_robot("tb3_3", ("tb3_0", "tb3_2"))[0] == "tb3_0"
    assert next_robot("", ("tb3_0", "tb3_2"))[0] == "tb3_0"
