"""Reading and writing ROS 1 bags without ROS: the ``rosbags`` library only (no rospy, no rosbag).

Reading (:func:`read_bag`) turns each topic of a bag into numpy arrays (:class:`TopicData`):
the bag (receive) time ``t`` of every message, its ``header.stamp`` when the type has one, and
per-type fields (``x``, ``y``, ``yaw`` for poses, ``v``, ``w`` for twists, ...). Errors are
:class:`BagError` subclasses with a message naming the file, the topic and the message:

* :class:`BagUnreadableError`: not a bag, truncated, unindexed, or a message that does not
  deserialize;
* :class:`BagTopicMissingError`: a topic the caller requires is not in the bag (or has no
  message);
* :class:`BagDataError`: a message carries NaN or Inf in a numeric field (by default; see
  ``nan`` of :func:`read_bag`).

Writing (:class:`BagWriter`) uses ``rosbags.rosbag1.Writer``; it is what the hardware-CSV
converter and the tests' synthetic bags use.

The executor's typed status, ``trajectory_tracking/TrackingStatus`` (``/executor/status``), is
registered in the type store from ``msg/TrackingStatus.msg``
(:func:`trajectory_tracking.status_fields.msg_definition`; without the file, or for a bag
recorded with another version of it, from the definition the bag carries). Its numeric
fields go to :attr:`TopicData.fields` (NaN there means "not available", never an error) and
each message as a status dictionary to :attr:`TopicData.records`. Bags recorded before it
have a ``std_msgs/String`` of JSON on ``/executor/status``: their text is in
:attr:`TopicData.text`, as for any ``String``.

Everything ROS 1 specific comes from ``rosbags``' ROS 1 Noetic type store
(``get_typestore(Stores.ROS1_NOETIC)``): messages are its classes, serialized with
``serialize_ros1`` and read with ``deserialize_ros1``; a connection's definition and MD5 sum
are its ``generate_msgdef`` (what ``rosbag record`` writes, so ``rosbag play``, ``rostopic
echo`` and ROS's ``rosbag`` Python API accept the files).

Compatibility: every ``rosbags`` >= 0.10 (Python >= 3.10) has that type store, and so does the
0.9 line (the last for Python 3.8/3.9) from 0.9.20 on. What 0.9 lacks, the only difference
handled here: a reader's ``Connection.msgdef`` is the definition text itself, not a
``MessageDefinition`` with ``.data`` (:func:`rewrite_bag` takes either). Releases before
0.9.20 have no type store (ROS 2 types only, no ``Header.seq``, no ROS 1 serializer before
0.9.16); they are refused with a :class:`BagError` saying to upgrade.
"""

# The implementation lives in bag_base (topics, errors, types), bag_read, bag_status and bag_write;
# this module is the one callers import.
from .bag_base import (
    CMD_VEL,
    DELIVERED_ZB,
    DELIVERED_ZC,
    MIN_ROSBAGS_09,
    ODOM,
    RAW_ZB,
    RAW_ZC,
    RECORDED_TOPICS,
    REFERENCE,
    REQUEST,
    RUN_CONTROL,
    STATUS,
    STATUS_JSON,
    TICK,
    TRANSMISSIONS,
    TUNING_UPDATES,
    BagData,
    BagDataError,
    BagError,
    BagTopicMissingError,
    BagUnreadableError,
    PathLike,
    TopicData,
    _serde,
    normalize_topic,
    register_msg,
)
from .bag_read import REINDEX_TIMEOUT_S, bag_topics, is_unindexed, read_bag, reindexed_copy
from .bag_status import STATUS_JSON_MATCH_S, status_dicts
from .bag_write import BagWriter, rewrite_bag, ros1_msgdef

__all__ = [
    "CMD_VEL",
    "DELIVERED_ZB",
    "DELIVERED_ZC",
    "MIN_ROSBAGS_09",
    "ODOM",
    "RAW_ZB",
    "RAW_ZC",
    "RECORDED_TOPICS",
    "REFERENCE",
    "REINDEX_TIMEOUT_S",
    "REQUEST",
    "RUN_CONTROL",
    "STATUS",
    "STATUS_JSON",
    "STATUS_JSON_MATCH_S",
    "TICK",
    "TRANSMISSIONS",
    "TUNING_UPDATES",
    "BagData",
    "BagDataError",
    "BagError",
    "BagTopicMissingError",
    "BagUnreadableError",
    "BagWriter",
    "PathLike",
    "TopicData",
    "_serde",
    "bag_topics",
    "is_unindexed",
    "normalize_topic",
    "read_bag",
    "register_msg",
    "reindexed_copy",
    "rewrite_bag",
    "ros1_msgdef",
    "status_dicts",
]
