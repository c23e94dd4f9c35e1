"""``report`` on an interrupted recording: an unindexed ``.bag.active`` (the recorder was killed).

The unindexed bag is made from a committed one as ``rosbag record`` leaves it until it closes
the bag: the chunks without the index after them, and ``index_pos = 0`` in the header.
"""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

from trajectory_tracking import bagio
from trajectory_tracking.cli import report as cli

BAGS = Path(__file__).resolve().parents[1] / "bags"


def unindexed(tmp_path: Path, name: str = "run_2026-01-01-00-00-00.bag.active") -> Path:
    """``closed_loop.bag`` as a killed ``rosbag record`` leaves it: cut before its index, ``index_pos = 0``.

    With ROS 1's ``rosbag`` Python module the bag is first rewritten by it in 16 KB chunks (as
    the recorder writes them: ``rosbag reindex`` expects its header layout).
    """
    src = BAGS / "closed_loop.bag"
    try:
        import rosbag
    except ImportError:
        rosbag = None
    if rosbag is not None:
        rewritten = tmp_path / "rewritten.bag"
        with rosbag.Bag(str(src)) as inp, rosbag.Bag(str(rewritten), "w", chunk_threshold=16 * 1024) as out:
            for topic, msg, t in inp.read_messages(raw=True):
                out.write(topic, msg, t, raw=True)
        data = bytearray(rewritten.read_bytes())
        rewritten.unlink()
    else:
        data = bytearray(src.read_bytes())
    i = data.find(b"index_pos=", 0, 4096)
    assert i > 0
    index_pos = int.from_bytes(data[i + 10:i + 18], "little")
    assert 0 < index_pos < len(data)
    data = data[:index_pos]
    data[i + 10:i + 18] = bytes(8)
    out_path = tmp_path / name
    out_path.write_bytes(bytes(data))
    return out_path


def test_an_unindexed_bag_is_recognised(tmp_path):
    assert not bagio.is_unindexed(BAGS / "closed_loop.bag")
    assert bagio.is_unindexed(unindexed(tmp_path))


def test_without_rosbag_report_says_in_one_line_how_to_reindex(tmp_path, monkeypatch, capsys):
    bag = unindexed(tmp_path)
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert cli.main([str(bag), "--no-figures"]) == cli.EXIT_ERROR
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    assert f"`rosbag reindex {bag}`" in err[0] and "not indexed" in err[0]


@pytest.mark.skipif(shutil.which("rosbag") is None or importlib.util.find_spec("rosbag") is None,
                    reason="needs ROS 1's rosbag command and module")
def test_report_reads_a_reindexed_copy_and_leaves_the_file(tmp_path, capsys):
    bag = unindexed(tmp_path)
    before = bag.read_bytes()
    assert cli.main([str(bag), "--no-figures", "--fail-on-violation"]) == 0
    out = capsys.readouterr().out
    assert "is not indexed" in out and "reindexed copy" in out
    assert bag.read_bytes() == before  # the original untouched
    assert (tmp_path / "run_2026-01-01-00-00-00" / "metrics.json").is_file()  # named without .bag.active
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run_2026-01-01-00-00-00", bag.name]
