"""The planner node's configuration: its parameters and its robot's executor's (rospy).

:func:`robot_names` moves the names into a robot's namespace, :func:`executor_settings` reads the
window's settings that follow the executor (gains, limits, controller, start distance; again on
each robot switch), :func:`read_config` the rest (:mod:`trajectory_tracking.nodes.planner`).
"""

from __future__ import annotations

import math
import os
from typing import Any, Dict, Optional, Tuple

import rospy

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.model import RobotLimits
from trajectory_tracking.multi_robot import parse_namespaces, robot_topic
from trajectory_tracking.nodes.common import get_param
from trajectory_tracking.params import Param, declared
from trajectory_tracking.planner import Gains

PARAMS = declared("planner")
"""The node's parameters (names, defaults, ranges; meanings in ``config/planner.yaml``)."""


def _opt_float(raw: Any, name: str) -> Optional[float]:
    """A gain parameter: unset/``""``/None -> None (tuned), else a finite number."""
    if raw is None or raw == "":
        return None
    try:
        val = float(raw)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: must be a number or empty, got {raw!r}") from None
    if not math.isfinite(val):
        raise ParameterError(f"{name}: must be finite, got {raw!r}")
    return val


def robot_names(robot_ns: str, executor_ns: str, pose_topic: str, cmd_vel_topic: str) -> Tuple[str, str, str]:
    """``(executor_ns, pose_topic, cmd_vel_topic)`` of the robot ``robot_ns`` (``""``: as given).

    Raises:
        ParameterError: ``robot_ns`` is not one plain name.
    """
    if not robot_ns:
        return executor_ns.rstrip("/"), pose_topic, cmd_vel_topic
    if len(parse_namespaces(robot_ns, "robot_ns")) != 1:
        raise ParameterError(f"robot_ns: one robot namespace (tb3_0, ...), got {robot_ns!r}")
    return (robot_topic(robot_ns, executor_ns).rstrip("/"), robot_topic(robot_ns, pose_topic),
            robot_topic(robot_ns, cmd_vel_topic))


def executor_settings(ns: str) -> Dict[str, Any]:
    """The window's settings that follow the executor ``ns`` (``/tb3_1/executor``).

    The preview's gains (this node's ``~k``/``~m`` when set, else the executor's; unset: tuned by
    (2.18)), ``tune_margin``, the limits, the controller, ``max_start_error_m``: the
    :class:`~trajectory_tracking.planner_ui.PlannerConfig` fields of those names.
    """
    executor = declared("executor")

    def ex(name: str) -> Any:
        """The executor's parameter ``name``, or its declared default."""
        return rospy.get_param(f"{ns}/{name}", executor[name].default)

    def own_or_executor(decl: Param) -> Any:
        """This node's parameter when set (``""``: unset), else the executor's (preview gains, controller)."""
        if rospy.has_param("~" + decl.name):
            return get_param(decl)
        return ex(decl.name)

    k = _opt_float(own_or_executor(PARAMS["k"]), "k")
    m = _opt_float(own_or_executor(PARAMS["m"]), "m")
    return {
        "gains": Gains(k=k, m=m, margin=float(ex("tune_margin"))),
        "limits": RobotLimits(float(ex("v_max_mps")), float(ex("w_max_radps")), float(ex("l_m"))),
        "controller": str(own_or_executor(PARAMS["controller"]) or executor["controller"].default),
        "max_start_error_m": float(ex("max_start_error_m")),
    }


def read_config() -> Tuple[Any, str, float, int, str, str, str]:
    """Planner parameters -> (PlannerConfig, pose topic, send wait, stop repeats, executor ns, ...).

    The last two: the ``cmd_vel`` topic and the robot namespace (``""``: one robot).
    """
    from trajectory_tracking.planner_ui import PlannerConfig

    robot_ns = get_param(PARAMS["robot_ns"])
    ns, pose_topic, cmd_vel_topic = robot_names(robot_ns, get_param(PARAMS["executor_ns"]),
                                                get_param(PARAMS["pose_topic"]),
                                                get_param(PARAMS["cmd_vel_topic"]))
    w = get_param(PARAMS["arena_width_m"])
    h = get_param(PARAMS["arena_height_m"])
    x_min, y_min = get_param(PARAMS["arena_x_min_m"]), get_param(PARAMS["arena_y_min_m"])
    home = os.path.join(os.environ.get("ROS_HOME", os.path.expanduser("~/.ros")), "trajectory_tracking")
    save_dir, screenshot = get_param(PARAMS["save_dir"]), get_param(PARAMS["screenshot_path"])
    cfg = PlannerConfig(
        arena_width_m=w, arena_height_m=h,
        arena_x_min_m=-w / 2 if x_min is None else x_min,
        arena_y_min_m=-h / 2 if y_min is None else y_min,
        window_px=(get_param(PARAMS["window_width_px"]), get_param(PARAMS["window_height_px"])),
        speed_mps=get_param(PARAMS["speed_mps"]), speed_step_mps=get_param(PARAMS["speed_step_mps"]),
        speed_min_mps=get_param(PARAMS["speed_min_mps"]), ds_m=get_param(PARAMS["ds_m"]),
        load_file=get_param(PARAMS["load_file"]),
        save_dir=os.path.expanduser(os.path.join(home, "drawn") if save_dir is None else save_dir),
        screenshot_path=os.path.expanduser(
            os.path.join(home, "planner.png") if screenshot is None else screenshot),
        fps=get_param(PARAMS["fps"]),
        robot=robot_ns, **executor_settings(ns),
    )
    return (cfg, pose_topic, get_param(PARAMS["send_wait_s"]), get_param(PARAMS["stop_repeats"]), ns,
            cmd_vel_topic, robot_ns)
