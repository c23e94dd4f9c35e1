"""Declarations of every node's private parameters: name, default, type, unit and range (pure, no ROS).

One tuple of :class:`Param` per node (:data:`NODES`). The nodes read each parameter through
``trajectory_tracking.nodes.common.get_param(declaration)``, which validates type, finiteness and
range from the declaration; the executor's control parameters are validated by
:class:`~trajectory_tracking.executor.ExecutorParams`, whose defaults they take.

The meaning of each parameter lives in the node's commented reference, ``config/<node>.yaml``
(the executor's is ``config/burger.yaml`` + ``config/executor.yaml``, :data:`CONFIG_FILES`), one
line per parameter::

    name: default   # [unit] range; meaning

``test/unit/test_config_reference.py`` checks that each reference lists exactly the declared
names, with the declared defaults, units and ranges (:meth:`Param.range_text`), so the two
cannot drift. A parameter declared with ``default=None`` is optional (unset means something,
e.g. ``k`` tuned by (2.18)); its line is commented out in the YAML.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Dict, Optional, Tuple

from trajectory_tracking.burger_model import MODELS as ROBOT_MODELS
from trajectory_tracking.burger_model import BurgerModelParams
from trajectory_tracking.controllers import registry
from trajectory_tracking.executor import HEADING_SOURCES, START_ON, ExecutorParams
from trajectory_tracking.health import HealthThresholds
from trajectory_tracking.link_core import MODE_CHOICES as LINK_MODE_CHOICES
from trajectory_tracking.model import BURGER

DIMENSIONLESS = "-"
"""The unit of a dimensionless number (written ``[-]`` in the YAML)."""


@dataclass(frozen=True)
class Param:
    """One private parameter of a node.

    Attributes:
        name: the name without ``~`` (snake_case, unit suffix where it has one).
        default: the value when unset; ``None``: optional, no default (unset has a meaning).
        kind: ``float``, ``int``, ``bool`` or ``str``.
        unit: unit of a number (``"m/s"``, ``"Hz"``, :data:`DIMENSIONLESS`); ``""`` for
            strings and booleans.
        minimum: lower bound of a number (inclusive unless ``exclusive_minimum``).
        maximum: upper bound of a number (inclusive unless ``exclusive_maximum``).
        exclusive_minimum: ``minimum`` is strict (``> minimum``).
        exclusive_maximum: ``maximum`` is strict (``< maximum``).
        choices: the admissible values.
        allow_empty: for strings, whether ``""`` is accepted.
    """

    name: str
    default: Any
    kind: type = float
    unit: str = ""
    minimum: Optional[float] = None
    maximum: Optional[float] = None
    exclusive_minimum: bool = False
    exclusive_maximum: bool = False
    choices: Optional[Tuple[Any, ...]] = None
    allow_empty: bool = True

    def range_text(self) -> str:
        """The range as the YAML reference writes it.

        Returns:
            ``> 0``, ``>= -1``, ``in (0, 1]``, ``a | b | c`` (choices), ``non-empty`` (strings), or
            ``""`` (any value).
        """
        if self.choices is not None:
            return " | ".join(str(c) for c in self.choices)
        if self.kind is str and not self.allow_empty:
            return "non-empty"
        lo, hi = self.minimum, self.maximum
        if lo is not None and hi is not None:
            return (f"in {'(' if self.exclusive_minimum else '['}{lo:g}, {hi:g}"
                    f"{')' if self.exclusive_maximum else ']'}")
        if lo is not None:
            return f"{'>' if self.exclusive_minimum else '>='} {lo:g}"
        if hi is not None:
            return f"{'<' if self.exclusive_maximum else '<='} {hi:g}"
        return ""


def _pos(name: str, default: Any, unit: str, kind: type = float) -> Param:
    """A number ``> 0``."""
    return Param(name, default, kind, unit, minimum=0.0, exclusive_minimum=True)


def _nonneg(name: str, default: Any, unit: str) -> Param:
    """A number ``>= 0``."""
    return Param(name, default, float, unit, minimum=0.0)


def _str(name: str, default: Optional[str], allow_empty: bool = True) -> Param:
    return Param(name, default, str, allow_empty=allow_empty)


def _bool(name: str, default: Optional[bool]) -> Param:
    return Param(name, default, bool)


def _seed(default: int) -> Param:
    return Param("seed", default, int, DIMENSIONLESS, minimum=-1)


_EP = ExecutorParams()
_BM = BurgerModelParams()
_HT = HealthThresholds()
_ONE = DIMENSIONLESS

EXECUTOR_CONTROL: Tuple[Param, ...] = (
    Param("controller", _EP.controller, str, choices=registry.NAMES),
    Param("heading_source", _EP.heading_source, str, choices=HEADING_SOURCES),
    Param("start_on", _EP.start_on, str, choices=START_ON),
    _pos("l_m", _EP.l_m, "m"),
    _pos("v_max_mps", _EP.v_max_mps, "m/s"),
    _pos("w_max_radps", _EP.w_max_radps, "rad/s"),
    _bool("allow_limits_above_robot", _EP.allow_limits_above_robot),
    _pos("max_start_error_m", _EP.max_start_error_m, "m"),
    _str("frame_id", _EP.frame_id),
    Param("arena_x_min_m", _EP.arena_x_min_m, float, "m"),
    Param("arena_x_max_m", _EP.arena_x_max_m, float, "m"),
    Param("arena_y_min_m", _EP.arena_y_min_m, float, "m"),
    Param("arena_y_max_m", _EP.arena_y_max_m, float, "m"),
    _nonneg("jump_speed_margin_mps", _EP.jump_speed_margin_mps, "m/s"),
    _nonneg("jump_noise_m", _EP.jump_noise_m, "m"),
    _nonneg("jump_turn_margin_radps", _EP.jump_turn_margin_radps, "rad/s"),
    _nonneg("jump_noise_rad", _EP.jump_noise_rad, "rad"),
    _pos("zc_distance_tolerance_m", _EP.zc_distance_tolerance_m, "m"),
    _pos("zc_heading_tolerance_rad", _EP.zc_heading_tolerance_rad, "rad"),
    _nonneg("zc_pair_wait_s", _EP.zc_pair_wait_s, "s"),
    _pos("k", _EP.k, "1/s"),
    _nonneg("m", _EP.m, "m"),
    Param("tune_margin", _EP.tune_margin, float, _ONE, minimum=0.0, maximum=1.0, exclusive_minimum=True),
    _pos("epsilon_m", _EP.epsilon_m, "m"),
    Param("p", _EP.p, float, _ONE, minimum=0.0, maximum=1.0, exclusive_maximum=True),
    _nonneg("noise_v_max_mps", _EP.noise_v_max_mps, "m/s"),
    _nonneg("noise_w_max_radps", _EP.noise_w_max_radps, "rad/s"),
    _nonneg("delay_s", _EP.delay_s, "s"),
    _nonneg("link_delay_s", _EP.link_delay_s, "s"),
    _pos("clock_offset_tolerance_s", _EP.clock_offset_tolerance_s, "s"),
    _pos("rate_hz", _EP.rate_hz, "Hz"),
    _pos("pose_timeout_s", _EP.pose_timeout_s, "s"),
    _nonneg("clock_back_tolerance_s", _EP.clock_back_tolerance_s, "s"),
    _pos("heartbeat_timeout_s", _EP.heartbeat_timeout_s, "s"),
    _pos("odom_timeout_s", _EP.odom_timeout_s, "s"),
    _bool("odom_watchdog", _EP.odom_watchdog),
    _nonneg("segment_pause_s", _EP.segment_pause_s, "s"),
    _pos("request_retry_s", _EP.request_retry_s, "s"),
    _nonneg("request_lead_s", _EP.request_lead_s, "s"),
    _nonneg("delay_bound_s", _EP.delay_bound_s, "s"),
    Param("estimate_gain", _EP.estimate_gain, float, _ONE, minimum=0.0, maximum=1.0, exclusive_minimum=True),
    _pos("estimate_min_step_m", _EP.estimate_min_step_m, "m"),
    _str("estimator", _EP.estimator),  # "" or an estimator's registry name: checked by ExecutorParams
    _pos("history_s", _EP.history_s, "s"),
    _bool("compensate_pose_age", _EP.compensate_pose_age),
    _str("tube_table", _EP.tube_table),  # "" or a sweep_tubes.json (trajectory_tracking.tube_status)
    Param("tube_probability", _EP.tube_probability, float, _ONE, minimum=0.0, maximum=1.0,
          exclusive_minimum=True, exclusive_maximum=True),
)
"""The executor's control parameters: validated by ``ExecutorParams.from_mapping``, defaults from it."""

EXECUTOR_NODE: Tuple[Param, ...] = (
    _str("trajectory", ""),
    _str("trajectory_topic", "trajectory", allow_empty=False),
    _str("zb_topic", "link/zb/pose", allow_empty=False),
    _str("zc_topic", "link/zc/pose", allow_empty=False),
    _str("cmd_vel_topic", "cmd_vel", allow_empty=False),
    _str("request_topic", "link/request", allow_empty=False),
    _str("heartbeat_topic", "link/heartbeat"),
    _str("odom_topic", "odom"),
    _bool("exit_on_finish", True),
    _bool("exit_on_error", True),
    _str("output_dir", ""),
    Param("loop", "monotonic", str, choices=("monotonic", "rate", "timer")),
    _bool("phase_lock", True),
    _nonneg("phase_lock_max_us", 150.0, "us"),
    _nonneg("phase_lock_target_us", 1000.0, "us"),
    Param("phase_lock_gain", 0.3, float, _ONE, minimum=0.0, maximum=1.0, exclusive_minimum=True),
    _nonneg("pull_in_us", 2500.0, "us"),
    _nonneg("catchup_s", 1.0, "s"),
    _pos("catchup_margin_us", 1500.0, "us"),
    _pos("status_rate_hz", 10.0, "Hz"),
    _pos("reference_rate_hz", 30.0, "Hz"),
    _pos("marker_rate_hz", 2.0, "Hz"),
    _nonneg("diagnostics_rate_hz", 1.0, "Hz"),
    _pos("diag_pose_age_warn_s", _HT.pose_age_warn_s, "s"),
    _pos("diag_pose_age_error_s", _HT.pose_age_error_s, "s"),
    _nonneg("diag_pose_rate_warn_hz", _HT.pose_rate_warn_hz, "Hz"),
    _nonneg("diag_pose_rate_error_hz", _HT.pose_rate_error_hz, "Hz"),
    Param("diag_cmd_rate_warn_ratio", _HT.cmd_rate_warn_ratio, float, _ONE, minimum=0.0, maximum=1.0,
          exclusive_minimum=True),
    Param("diag_cmd_rate_error_ratio", _HT.cmd_rate_error_ratio, float, _ONE, minimum=0.0, maximum=1.0,
          exclusive_minimum=True),
    _pos("diag_rate_window_s", _HT.rate_window_s, "s"),
    _bool("publish_ticks", True),
)
"""The executor node's own parameters (topics, loop, outputs), read by ``get_param``."""

EXECUTOR: Tuple[Param, ...] = EXECUTOR_CONTROL + EXECUTOR_NODE

ROBOT_SIM: Tuple[Param, ...] = (
    _pos("integration_rate_hz", 400.0, "Hz"),
    _pos("odom_rate_hz", 100.0, "Hz"),
    _pos("v_max_mps", BURGER.v_max, "m/s"),
    _pos("w_max_radps", BURGER.w_max, "rad/s"),
    _pos("cmd_timeout_s", 0.5, "s"),
    _nonneg("noise_v_mps", 0.01, "m/s"),
    _nonneg("noise_w_radps", 0.05, "rad/s"),
    Param("noise_model", "smooth", str, choices=("smooth", "uniform")),
    _pos("noise_f_max_hz", 1.0, "Hz"),
    _seed(0),
    Param("initial_x_m", 0.0, float, "m"),
    Param("initial_y_m", 0.0, float, "m"),
    Param("initial_theta_rad", 0.0, float, "rad"),
    _str("initial_pose_from_trajectory", ""),
    Param("initial_offset_x_m", 0.0, float, "m"),
    Param("initial_offset_y_m", 0.0, float, "m"),
    Param("initial_offset_theta_rad", 0.0, float, "rad"),
    _pos("base_point_offset_m", BURGER.l, "m"),
    _str("odom_frame", "odom", allow_empty=False),
    _str("base_frame", "base_footprint", allow_empty=False),
    _bool("publish_tf", True),
    _str("world_frame", "world"),
    # the robot model (config/burger_model.yaml): kinematic, or the calibrated Burger
    Param("model", "kinematic", str, choices=ROBOT_MODELS),
    _nonneg("burger_dead_time_s", _BM.dead_time_s, "s"),
    _nonneg("burger_wheel_tau_s", _BM.wheel_tau_s, "s"),
    _pos("burger_wheel_accel_max_radps2", _BM.wheel_accel_max_radps2, "rad/s^2"),
    _nonneg("burger_wheel_speed_step_radps", _BM.wheel_speed_step_radps, "rad/s"),
    _pos("burger_wheel_speed_max_radps", _BM.wheel_speed_max_radps, "rad/s"),
    _pos("burger_wheel_radius_m", _BM.wheel_radius_m, "m"),
    _pos("burger_wheel_separation_m", _BM.wheel_separation_m, "m"),
    _pos("burger_speed_gain", _BM.speed_gain, _ONE),
    _pos("burger_turn_gain", _BM.turn_gain, _ONE),
    _pos("burger_wheel_ratio", _BM.wheel_ratio, _ONE),
    Param("burger_heading_offset_rad", _BM.heading_offset_rad, float, "rad", minimum=-3.14159,
          maximum=3.14159),
    _nonneg("burger_noise_v_mps", _BM.noise_v_mps, "m/s"),
    _nonneg("burger_noise_w_radps", _BM.noise_w_radps, "rad/s"),
)

MOCAP_SIM: Tuple[Param, ...] = (
    _pos("rate_hz", 10.0, "Hz"),
    _pos("base_point_offset_m", BURGER.l, "m"),
    _nonneg("position_noise_m", 0.0005, "m"),
    Param("position_noise_model", "gaussian", str, choices=("gaussian", "bounded")),
    _nonneg("orientation_noise_rad", 0.0, "rad"),
    _seed(1),
    _str("topic_prefix", "/vrpn_client_node"),
    _str("base_body", "zb", allow_empty=False),
    _str("centroid_body", "zc", allow_empty=False),
    _str("frame_id", "world", allow_empty=False),
    _bool("broadcast_tf_base_body", True),
    _bool("broadcast_tf_centroid_body", True),
    _str("odom_topic", "odom", allow_empty=False),
    _pos("max_odom_age_s", 0.5, "s"),
    _nonneg("catchup_s", 0.3, "s"),
    _str("robot_namespaces", ""),
)

LINK: Tuple[Param, ...] = (
    Param("mode", "auto", str, choices=LINK_MODE_CHOICES),
    Param("controller", "robust", str, choices=registry.NAMES),
    _nonneg("delay_s", 0.0, "s"),
    _nonneg("jitter_s", 0.0, "s"),
    Param("drop_probability", 0.0, float, _ONE, minimum=0.0, maximum=1.0),
    _bool("heartbeat", True),
    _pos("heartbeat_rate_hz", 5.0, "Hz"),
    _seed(2),
    _str("zb_topic", "/vrpn_client_node/zb/pose", allow_empty=False),
    _str("zc_topic", "/vrpn_client_node/zc/pose", allow_empty=False),
    _pos("transmissions_rate_hz", 1.0, "Hz"),
)

PLANNER: Tuple[Param, ...] = (
    _pos("arena_width_m", 1.5, "m"),
    _pos("arena_height_m", 1.5, "m"),
    Param("arena_x_min_m", None, float, "m"),
    Param("arena_y_min_m", None, float, "m"),
    _pos("window_width_px", 1100, "px", int),
    _pos("window_height_px", 760, "px", int),
    _pos("fps", 30.0, "Hz"),
    _pos("speed_mps", 0.05, "m/s"),
    _pos("speed_step_mps", 0.005, "m/s"),
    _pos("speed_min_mps", 0.005, "m/s"),
    _pos("ds_m", 0.005, "m"),
    _str("executor_ns", "/executor"),
    Param("controller", None, str, choices=registry.NAMES),
    _pos("k", None, "1/s"),
    _nonneg("m", None, "m"),
    _str("pose_topic", "/vrpn_client_node/zb/pose", allow_empty=False),
    _str("load_file", ""),
    _bool("load_at_start", False),
    _str("save_dir", None),
    _str("screenshot_path", None),
    _pos("send_wait_s", 3.0, "s"),
    _pos("stop_repeats", 5, _ONE, int),
    _str("cmd_vel_topic", "cmd_vel", allow_empty=False),
    _str("robot_ns", ""),
)

WAIT_NODES: Tuple[Param, ...] = (
    _str("nodes", ""),
    _pos("poll_s", 0.5, "s"),
    _pos("start_timeout_s", 60.0, "s"),
)

CHECK_HARDWARE: Tuple[Param, ...] = (
    _bool("vrpn", True),
    _str("server", ""),
    Param("controller", _EP.controller, str, choices=registry.NAMES),
)

NODES: Dict[str, Tuple[Param, ...]] = {
    "executor": EXECUTOR,
    "robot_sim": ROBOT_SIM,
    "mocap_sim": MOCAP_SIM,
    "link": LINK,
    "planner": PLANNER,
    "check_hardware": CHECK_HARDWARE,
    "wait_nodes": WAIT_NODES,
}
"""Every node's declarations, by node name."""

CONFIG_FILES: Dict[str, Tuple[str, ...]] = {
    "executor": ("burger.yaml", "executor.yaml"),
    "robot_sim": ("robot_sim.yaml", "burger_model.yaml"),
    "mocap_sim": ("mocap_sim.yaml",),
    "link": ("link.yaml",),
    "planner": ("planner.yaml",),
    "check_hardware": ("check_hardware.yaml",),
    "wait_nodes": ("wait_nodes.yaml",),
}
"""The commented reference of each node, files under ``config/`` (loaded in this order)."""


def declared(node: str) -> Dict[str, Param]:
    """The declarations of ``node`` by name.

    Raises:
        KeyError: unknown node.
    """
    return {p.name: p for p in NODES[node]}


def control_names() -> Tuple[str, ...]:
    """Names of the executor's control parameters (the fields of ``ExecutorParams``)."""
    return tuple(f.name for f in fields(ExecutorParams))
