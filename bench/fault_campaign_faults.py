"""Fault kinds of ``bench/fault_campaign.py``: how each run is drawn and what it expects.

:func:`draw` turns ``(seed, index)`` into a run spec (a JSON-able dict): the fault kind, the
mode, the launch arguments, extra parameters, the injection's own random numbers and what the
run must show (``expect``: ``"run"`` a normal run; ``"refuse"`` a node refuses to start: one
FATAL/ERROR line matching ``line``, a non-zero exit of ``node``, zero commands; ``"warn"`` one
line matching ``line``, the run goes on; ``"stopped"`` the line, every command zero).
The injections themselves run inside the graph run (``fault_campaign_worker.py``).
"""
import random

from trajectory_tracking.controllers import registry

# the campaign's classes of runs (a pose stream, triggers, open loop), each run by the controller
# the executor's former mode of that name ran (the launch argument is the controller)
MODES = ("closed_loop", "intermittent", "open_loop")
CL = ("closed_loop",)
CL_INT = ("closed_loop", "intermittent")

# name -> applicable modes
KINDS = {
    "pose_frame": CL, "pose_far": CL, "pose_flip": CL, "pose_zc_on_zb": CL, "pose_other_robot": CL,
    "path_far": CL, "pose_burst": CL, "mocap_240hz": CL_INT,
    "param_typo": CL, "param_string": CL, "param_range": CL, "param_limits": CL,
    "csv_malformed": CL, "delay_unservable": CL, "clock_back_step": CL,
    "kill_link": MODES, "kill_mocap_sim": MODES, "kill_robot_sim": MODES, "sigstop_node": MODES,
    "drops": CL_INT, "delay_jitter": CL_INT,
}

# (node, parameter, value, expect, line regex)
TYPOS = [("executor", "pose_timout_s", 0.5, "~pose_timout_s: unknown parameter"),
         ("executor", "kk", 2.0, "~kk: unknown parameter"),
         ("link", "drop_probabilty", 0.1, "~drop_probabilty: unknown parameter"),
         ("mocap_sim", "rate_hzz", 10.0, "~rate_hzz: unknown parameter"),
         ("robot_sim", "cmd_timeout", 0.5, "~cmd_timeout: unknown parameter")]
STRINGS = [("executor", "k", "'2.5'", "k"), ("executor", "pose_timeout_s", "'0.5'", "pose_timeout_s"),
           ("link", "delay_s", "'0.1'", "delay_s"), ("mocap_sim", "rate_hz", "'10'", "rate_hz"),
           ("robot_sim", "cmd_timeout_s", "'0.5'", "cmd_timeout_s")]
RANGES = [("executor", "k", -1.0, "refuse", "k"),
          ("executor", "pose_timeout_s", -0.5, "refuse", "pose_timeout_s"),
          ("executor", "max_start_error_m", 0.0, "refuse", "max_start_error_m"),
          ("link", "drop_probability", 1.5, "refuse", "drop_probability"),
          ("mocap_sim", "rate_hz", -10.0, "refuse", "rate_hz"),
          ("robot_sim", "odom_rate_hz", 0.0, "refuse", "odom_rate_hz"),
          ("executor", "m", 1e6, "warn", "m = .*times its default")]
LIMITS = [{"v_max_mps": 1.0, "w_max_radps": 10.0}, {"v_max_mps": 0.5}, {"w_max_radps": 5.0},
          {"v_max_mps": 0.23}]
KILLS = ("xmlrpc", "sigkill", "sigterm")
CSV_FAULTS = ("nan", "text", "time_backwards", "missing_column", "empty", "header_only", "inf",
              "duplicate_time")


def _extra(node, params):
    return {f"{node}_extra" if node != "executor" else "executor_extra": params}


def _yaml(d):
    return "{" + ", ".join(f"{k}: {v}" for k, v in d.items()) + "}"


def malformed_csv(fault, rng):
    """Text of a malformed trajectory CSV (``fault`` in :data:`CSV_FAULTS`)."""
    rows = [(0.02 * i, 0.5 - 0.001 * i, 0.001 * i) for i in range(50)]
    bad = rng.randrange(5, 45)
    lines = ["t,x,y"] + [f"{t:.3f},{x:.4f},{y:.4f}" for t, x, y in rows]
    if fault == "nan":
        lines[bad] = f"{rows[bad - 1][0]:.3f},nan,0.0"
    elif fault == "inf":
        lines[bad] = f"{rows[bad - 1][0]:.3f},0.1,inf"
    elif fault == "text":
        lines[bad] = "0.5,zero point five,0.1"
    elif fault == "time_backwards":
        lines[bad] = f"{rows[bad - 1][0] - 0.5:.3f},0.4,0.0"
    elif fault == "duplicate_time":
        lines[bad] = lines[bad - 1]
    elif fault == "missing_column":
        lines[bad] = f"{rows[bad - 1][0]:.3f},0.4"
    elif fault == "empty":
        lines = []
    elif fault == "header_only":
        lines = ["t,x,y"]
    return "\n".join(lines) + ("\n" if lines else "")


def draw(seed, index):
    """The spec of run ``index`` of the campaign ``seed`` (deterministic)."""
    rng = random.Random(f"{seed}:{index}")
    names = sorted(KINDS)
    kind = names[index % len(names)] if index >= 0 else rng.choice(names)
    mode = rng.choice(KINDS[kind])
    spec = {"index": index, "seed": seed, "kind": kind, "mode": mode,
            "args": {"controller": registry.controller_of_old_mode(mode)},
            "expect": "run", "line": None, "node": "executor", "inject_at_s": rng.uniform(1.0, 2.0),
            "run_s": rng.uniform(4.5, 6.0), "params": {}, "detail": "", "rng": rng.randrange(1 << 30)}
    spec["args"]["seed"] = rng.randrange(1000)
    sub = getattr(_Kinds, kind)
    sub(spec, rng)
    return spec


class _Kinds:
    """One static method per fault kind: fills the spec (``rng``: the run's generator)."""

    @staticmethod
    def _pose(spec, rng, what):
        spec.update(inject_s=rng.uniform(0.5, 2.0), inject_hz=rng.uniform(10, 40), expect="run",
                    line=r"pose gate: pose rejected \(", detail=what)

    pose_frame = staticmethod(lambda s, r: _Kinds._pose(s, r, r.choice(["map", "odom", "", "World"])))
    pose_far = staticmethod(lambda s, r: _Kinds._pose(s, r, r.choice(["1e9", "1e6", "-1e9", "50"])))
    pose_flip = staticmethod(lambda s, r: _Kinds._pose(s, r, "pi"))

    @staticmethod
    def pose_zc_on_zb(spec, rng):
        """The link's zb input is the zc body's topic (a swapped VRPN body): zb and zc at equal stamps.

        No pose may be used (each zb waits for its zc, and the pair fails): every command zero.
        """
        spec["args"]["link_extra"] = "{zb_topic: /vrpn_client_node/zc/pose}"
        spec.update(expect="warn", never_used=True, line=r"pose rejected \(zc_distance\)",
                    detail="link zb_topic = zc")

    @staticmethod
    def pose_other_robot(spec, rng):
        _Kinds._pose(spec, rng, f"{rng.uniform(0.3, 1.5):.3f}@{rng.uniform(-3.14, 3.14):.3f}")

    @staticmethod
    def path_far(spec, rng):
        d = rng.choice([2.0, 10.0, 1e3, 1e12])
        spec["args"]["executor_extra"] = "{trajectory: ''}"
        spec.update(expect="stopped", line="m from the robot.*max_start_error_m", detail=f"{d:g}", far_m=d)

    @staticmethod
    def pose_burst(spec, rng):
        rng.choice([2000, 5000])  # was the burst's size: kept, so the other draws stay those of the seed
        spec.update(inject_s=1.0, burst_n=10000, check_rate=True)
        spec["detail"] = str(spec["burst_n"])

    @staticmethod
    def mocap_240hz(spec, rng):
        spec["args"]["mocap_rate"] = 240.0
        spec.update(check_rate=True, detail="240")

    @staticmethod
    def param_typo(spec, rng):
        node, name, val, line = rng.choice(TYPOS)
        spec["args"].update(_extra(node, _yaml({name: val})))
        spec.update(expect="warn", line=line, node=node, detail=f"{node}:{name}")

    @staticmethod
    def param_string(spec, rng):
        node, name, val, pname = rng.choice(STRINGS)
        spec["args"].update(_extra(node, _yaml({name: val})))
        spec.update(expect="refuse", line=rf"{pname}\b.*(string|number|str)", node=node,
                    detail=f"{node}:{name}")

    @staticmethod
    def param_range(spec, rng):
        node, name, val, expect, line = rng.choice(RANGES)
        spec["args"].update(_extra(node, _yaml({name: val})))
        spec.update(expect=expect, line=line, node=node, detail=f"{node}:{name}={val:g}")

    @staticmethod
    def param_limits(spec, rng):
        lim = rng.choice(LIMITS)
        spec["args"]["executor_extra"] = _yaml(lim)
        spec.update(expect="refuse", line="above the robot", detail=_yaml(lim))

    @staticmethod
    def csv_malformed(spec, rng):
        fault = rng.choice(CSV_FAULTS)
        spec.update(expect="refuse", csv_fault=fault, line="bad.csv", detail=fault)

    @staticmethod
    def delay_unservable(spec, rng):
        delay = rng.uniform(0.6, 1.5)
        spec["args"]["delay"] = round(delay, 3)
        if rng.random() < 0.5:  # the timeout given explicitly: refused
            spec["args"]["pose_timeout"] = 0.5
            spec.update(expect="refuse", line="pose_timeout_s", detail=f"delay {delay:.2f} timeout 0.5")
        else:  # sim.launch derives the timeout: delay + jitter + a mocap period + 0.02 + 0.25
            spec["pose_timeout_s"] = round(delay, 3) + 0.1 + 0.02 + 0.25
            spec.update(detail=f"delay {delay:.2f} derived", run_s=spec["run_s"] + 2.0)

    @staticmethod
    def clock_back_step(spec, rng):
        spec.update(sim_time=True, back_s=rng.uniform(0.01, 0.09), line=None, detail="", check_hold=True)
        spec["detail"] = f"{spec['back_s']:.3f}"

    @staticmethod
    def _node_fault(spec, rng, how):
        targets = {"kill_link": "/link", "kill_mocap_sim": "/mocap_sim", "kill_robot_sim": "/robot_sim"}
        target = targets.get(spec["kind"]) or rng.choice(["/link", "/mocap_sim", "/robot_sim"])
        spec.update(target=target, how=how, stop_s=rng.uniform(0.3, 2.0), detail=f"{target} {how}")

    kill_link = staticmethod(lambda s, r: _Kinds._node_fault(s, r, r.choice(KILLS)))
    kill_mocap_sim = kill_link
    kill_robot_sim = kill_link
    sigstop_node = staticmethod(lambda s, r: _Kinds._node_fault(s, r, "sigstop"))

    @staticmethod
    def drops(spec, rng):
        p = round(rng.uniform(0.2, 0.8), 2)
        spec["args"]["drop"] = p
        spec["detail"] = f"drop {p}"

    @staticmethod
    def delay_jitter(spec, rng):
        d, j = round(rng.uniform(0.0, 0.3), 3), round(rng.uniform(0.0, 0.1), 3)
        spec["args"].update(delay=d, jitter=j)
        spec["detail"] = f"delay {d} jitter {j}"
        if d + j + 0.1 + 0.02 + 0.25 > 0.5:
            spec["pose_timeout_s"] = d + j + 0.1 + 0.02 + 0.25
