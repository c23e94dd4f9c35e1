"""Unit tests of the link's pure logic (no ROS)."""

from __future__ import annotations

import pytest

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.link_core import LinkCore


def test_immediate_stream_forwards_everything_in_order():
    link = LinkCore()
    assert link.is_immediate
    for k in range(5):
        link.offer("zb", k, 0.1 * k)
        link.offer("zc", -k, 0.1 * k)
        assert link.due(0.1 * k) == [("zb", k), ("zc", -k)]
    assert link.transmissions == 5 and link.stats.delivered["zc"] == 5


def test_delay_holds_samples_until_due():
    link = LinkCore(delay_s=0.25)
    link.offer("zb", "a", 1.0)
    link.offer("zb", "b", 1.1)
    assert link.due(1.2) == []
    assert link.next_due() == pytest.approx(1.25)
    assert link.due(1.25) == [("zb", "a")]
    assert link.due(1.34) == []
    assert link.due(1.35) == [("zb", "b")]
    assert link.transmissions == 2


def test_jitter_bounded_and_order_preserved():
    link = LinkCore(delay_s=0.05, jitter_s=0.2, seed=4)
    for k in range(200):
        link.offer("zb", k, 0.01 * k)
    dues = []
    while link.next_due() is not None:
        t = link.next_due()
        dues += [(t, p) for _, p in link.due(t)]
    assert [p for _, p in dues] == list(range(200))
    for t, p in dues:
        assert 0.01 * p + 0.05 <= t + 1e-12
    # every sample is at most delay + jitter late, unless held back by its predecessor
    assert max(t - 0.01 * p for t, p in dues) <= 0.25 + 1e-9


def test_drop_statistics_with_seed():
    n, p = 20000, 0.3
    link = LinkCore(drop_probability=p, seed=7)
    for k in range(n):
        link.offer("zb", k, float(k))
    delivered = len(link.due(float(n)))
    assert link.stats.dropped + delivered == n
    assert abs(link.stats.dropped / n - p) < 4 * (p * (1 - p) / n) ** 0.5
    # the seed makes it reproducible
    again = LinkCore(drop_probability=p, seed=7)
    for k in range(n):
        again.offer("zb", k, float(k))
    assert again.stats.dropped == link.stats.dropped
    assert LinkCore(drop_probability=1.0).stats.dropped == 0
    all_lost = LinkCore(drop_probability=1.0)
    all_lost.offer("zb", 1, 0.0)
    assert all_lost.due(1.0) == [] and all_lost.transmissions == 0


def test_on_request_gates_and_counts():
    link = LinkCore(mode="on_request", delay_s=0.1)
    for k in range(10):  # 1 s of 10 Hz samples, no request: nothing goes through
        link.offer("zb", ("b", k), 0.1 * k)
        link.offer("zc", ("c", k), 0.1 * k)
    assert link.due(5.0) == [] and link.transmissions == 0
    assert link.request(1.0)
    assert link.due(1.05) == []
    assert link.due(1.1) == [("zb", ("b", 9)), ("zc", ("c", 9))]  # the latest sample, both bodies
    assert link.transmissions == 1
    link.offer("zb", ("b", 10), 1.2)
    assert link.request(1.3) and link.request(1.4)
    out = link.due(2.0)
    assert [k for k, _ in out] == ["zb", "zc", "zb", "zc"]
    assert link.transmissions == 3 and link.stats.requests == 3


def test_on_request_before_any_sample_is_pending():
    link = LinkCore(mode="on_request")
    assert not link.request(0.0)
    assert link.due(0.5) == []
    link.offer("zb", "first", 0.6)  # served by the first sample
    assert link.due(0.6) == [("zb", "first")]
    link.offer("zb", "second", 0.7)
    assert link.due(0.7) == []  # the pending request was used up


def test_on_request_drops_whole_replies():
    link = LinkCore(mode="on_request", drop_probability=0.5, seed=1)
    link.offer("zb", 1, 0.0)
    link.offer("zc", 2, 0.0)
    served = sum(link.request(float(k)) for k in range(1000))
    out = link.due(2000.0)
    assert link.transmissions == served == link.stats.delivered["zc"] == len(out) // 2
    assert link.stats.dropped == 1000 - served
    assert 400 < served < 600


def test_stream_ignores_requests():
    link = LinkCore()
    assert not link.request(0.0)
    assert link.stats.requests == 1


@pytest.mark.parametrize("kwargs,name", [
    ({"delay_s": -0.1}, "delay_s"), ({"jitter_s": float("nan")}, "jitter_s"),
    ({"drop_probability": 1.5}, "drop_probability"), ({"mode": "udp"}, "mode"),
])
def test_bad_parameters(kwargs, name):
    with pytest.raises(ParameterError, match=name):
        LinkCore(**kwargs)


def test_link_mode_auto_resolves_from_the_controller_s_measures() -> None:
    """``mode: auto`` asks the registry: on_request for a controller that triggers, else stream."""
    from trajectory_tracking.controllers import registry
    from trajectory_tracking.errors import ParameterError
    from trajectory_tracking.link_core import resolve_mode

    for name in registry.NAMES:
        want = "on_request" if registry.get(name).measures.triggers else "stream"
        assert resolve_mode("auto", name) == want
    assert resolve_mode("auto", "intermittent") == "on_request" and resolve_mode("auto", "robust") == "stream"
    assert resolve_mode("stream", "intermittent") == "stream"  # explicit wins (tests of the executor)
    assert resolve_mode("on_request", "robust") == "on_request"
    with pytest.raises(ParameterError, match=r"^~controller: must be one of"):
        resolve_mode("auto", "closed_loop")
    with pytest.raises(ParameterError, match=r"^~mode: must be one of auto, stream, on_request"):
        resolve_mode("intermittent", "robust")
