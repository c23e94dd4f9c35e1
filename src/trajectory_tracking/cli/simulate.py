r"""``simulate``: offline simulation of a controller on a trajectory (no ROS master needed).

Examples::

    simulate --trajectory circle --controller continuous --k 2 --m 1 --l 0.3 \\
        --start 1.6,1,0.785 --plot circle.png
    simulate --trajectory lane_change --controller robust --l 2 --k 2 --m 5 \\
        --noise-v 0.1 --noise-w 0.5 --noise-relative-to command --delay-steps 4 --trials 1000
    simulate --trajectory circle --controller intermittent --dt 0.005 --epsilon 0.2 --p 0.25 \\
        --noise-v 0.1 --noise-w 0.1 --noise-relative-to reference --out run.csv
    simulate --trajectory circle_tb3 --controller robust --k 2 --m 0.05 --noise-v 0.01 --noise-w 1 \
        --delay 0.3 --drop 0.3 --estimator ekf --trials 200

``--estimator NAME`` (a registered estimator: orientation, two_points, estimate, ekf): the whole
pose is measured ``--delay`` late and lost with probability ``--drop``, and the controller is given
the estimator's pose; the summary adds the heading error ``θ − θ̂`` and the estimator's counts.
Without it the controller's own heading source is used, as before.

Defaults: ``--l`` 0.3 m, ``--v-max`` 1.5 m/s, ``--w-max`` 5 rad/s (the thesis' Experiment 1 scale);
for a trajectory whose name ends in ``_tb3`` the TurtleBot3 Burger: ``--l`` 0.0476 m, ``--v-max``
0.22 m/s, ``--w-max`` 2.84 rad/s. The limits are never clipped: the summary compares the largest
commands with them and with the guaranteed bounds, and checks (2.18).

``--model burger``: robot_sim's calibrated TurtleBot3 Burger (firmware clamp, dead time, lagging
wheels, wheel-radius and turn gains, heading offset; config/burger_model.yaml) executes the
commands instead of the unicycle; the noise bounds then default to the model's fitted ones, and no
error bound is claimed (the guarantees assume the kinematic robot).

Exit status: 0 on success, 2 on a bad parameter or input (``error: <what and where>`` on stderr).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from trajectory_tracking import control, model
from trajectory_tracking.burger_model import BurgerModelParams
from trajectory_tracking.cli import common
from trajectory_tracking.controllers import registry
from trajectory_tracking.errors import ParameterError, TrackingError, require
from trajectory_tracking.noise import NOISE_MODELS, RELATIVE_TO, NoiseModel
from trajectory_tracking.progress import Progress
from trajectory_tracking.simulation import (
    ALLOWANCE_FORMULA,
    CONTROLLERS,
    INTEGRATOR_NAMES,
    INTEGRATORS,
    SimResult,
    simulate,
)

PROGRESS_MIN_TRIALS = 1000
"""Runs with at least this many trials show a progress bar on stderr (when it is a terminal)."""

THESIS_L_M = 0.3
"""Default base-point offset ℓ [m] (thesis scale, Experiment 1)."""

THESIS_V_MAX_MPS = 1.5
"""Default ``v_max`` [m/s] (thesis scale, Experiment 1)."""

THESIS_W_MAX_RADPS = 5.0
"""Default ``w_max`` [rad/s] (thesis scale, Experiment 1)."""

CSV_COLUMNS = ("trial", "t", "x_b", "y_b", "theta", "v", "w", "e_norm", "bound", "trigger", "allowance")
"""Columns of ``--out`` (``allowance``: the discretisation allowance above an upper bound)."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``simulate``."""
    p = common.Parser(prog="simulate", description=__doc__.split("\n")[0],
                      formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trajectory", default="circle",
                   help="shipped name (circle, lane_change, ...) or CSV file")
    p.add_argument("--controller", choices=CONTROLLERS, default="continuous")
    p.add_argument("--k", type=float, default=1.0, help="gain k [1/s] of (2.8) (default 1)")
    p.add_argument("--m", type=float, default=1.0, help="saturation radius m [m] of (2.8) (default 1)")
    p.add_argument("--l", type=float, default=None,
                   help="base-point offset l [m] (default 0.3; 0.0476 for *_tb3 trajectories)")
    p.add_argument("--dt", type=float, default=None,
                   help="step [s] (default: the trajectory's sample period)")
    p.add_argument("--start", type=common.pose_arg, default=None, metavar="X,Y,THETA",
                   help="centroid pose z_c(0) [m], θ(0) [rad] "
                        "(default: base point on z_r(0), along the path)")
    common.model_argument(p)
    p.add_argument("--noise-v", type=float, default=None,
                   help="noise magnitude on v (m/s, or a fraction; default 0, --model burger: its fitted"
                        " bound)")
    p.add_argument("--noise-w", type=float, default=None,
                   help="noise magnitude on w (rad/s, or a fraction; default 0, --model burger: its fitted"
                        " bound)")
    p.add_argument("--noise-relative-to", choices=RELATIVE_TO, default="absolute",
                   help="absolute; reference: n̄_v = a v_r, n̄_w = b w_r; command: multiplies the command")
    p.add_argument("--noise-model", choices=NOISE_MODELS, default="uniform")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--delay", type=float, default=None, help="heading delay δ [s] (robust)")
    g.add_argument("--delay-steps", type=int, default=None, help="heading delay δ [steps] (robust)")
    p.add_argument("--heading-source", choices=("centroid", "base"), default="centroid",
                   help="positions the robust heading estimate (3.6) differences (default: centroid, "
                        "the thesis')")
    p.add_argument("--estimator", default=None, metavar="NAME",
                   help="pose estimator (registry name; default: the controller's heading source)")
    p.add_argument("--estimator-param", action="append", default=[], metavar="NAME=VALUE",
                   help="an estimator parameter (repeatable), e.g. use_yaw=1")
    p.add_argument("--drop", type=float, default=0.0, help="probability [-] in [0, 1) that a pose is lost")
    p.add_argument("--epsilon", type=float, default=None,
                   help="target radius ε [m] (intermittent, default 0.2)")
    p.add_argument("--p", type=float, default=None,
                   help="margin p ∈ [0, 1) of (4.16) (intermittent, default 0.25)")
    p.add_argument("--trials", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--integrator", choices=INTEGRATORS, default="euler")
    p.add_argument("--v-max", type=float, default=None, help="v_max [m/s] (default 1.5; 0.22 for *_tb3)")
    p.add_argument("--w-max", type=float, default=None, help="w_max [rad/s] (default 5; 2.84 for *_tb3)")
    p.add_argument("--out", type=Path, default=None, help="CSV file: " + ",".join(CSV_COLUMNS))
    p.add_argument("--plot", type=Path, default=None, help="PNG file")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


def _fmt(x: Optional[float], spec: str = ".4g") -> str:
    return "-" if x is None else format(x, spec)


def _allowance_text(res: SimResult, summ: Sequence[Dict[str, Any]]) -> str:
    """``"the Euler discretisation allowance of X m (Σ ℓ (h w)²/2 ...)"`` for the header."""
    upper = [d for d in summ if d["bound"] is not None and not d["bound_exact"]]
    x = max(d["allowance"] for d in upper)
    name = INTEGRATOR_NAMES.get(res.integrator, res.integrator)
    formula = ALLOWANCE_FORMULA.get(res.integrator, "")
    since = "since the last trigger" if registry.get(res.controller).measures.triggers else "since t = 0"
    most = "up to " if len(upper) > 1 and any(d["allowance"] != x for d in upper) else ""
    return (f"the {name} discretisation allowance of {most}{x:.3g} m ({formula} {since}, executed w: "
            f"the integrator's base-point remainder)")


def format_summary(res: SimResult) -> str:
    """The summary printed by ``simulate``: what is compared with what, then one row per group.

    An upper bound ((3.8), e_upper (4.14)) is violated by samples above it beyond the
    discretisation allowance (``SimResult.discretisation_allowance``); the exact solution (2.10)
    of ``continuous`` without noise is not an upper bound, so its groups report the deviation
    ``max |‖e‖ − (2.10)|`` (and per unit step ``h``) instead of violations; the velocity bounds
    (2.15)/(4.25) hold at every sample, with no allowance.
    """
    summ = res.summary()
    exact = any(d["bound_exact"] for d in summ)
    upper = any(d["bound"] is not None and not d["bound_exact"] for d in summ)
    head = ["group", "trials", "RMS e", "max e", "final e", "max|v|", "v bound", "v_max",
            "max|w|", "w bound", "w_max", "e bound", "e violations"]
    if exact:
        head += ["|e-(2.10)|", "per h"]
    head += ["v,w violations", "triggers"]
    rows: List[Sequence[str]] = [head]
    for d in summ:
        kind = "none" if d["bound"] is None else d["bound"] + (" exact" if d["bound_exact"] else "")
        viol = "-" if d["bound_violations"] is None else str(d["bound_violations"])
        if d["bound_crossings"]:
            viol += f" ({d['bound_crossings']} within)" if not d["bound_violations"] else ""
        row = [d["label"], str(d["trials"]), _fmt(d["rms"]), _fmt(d["max"]), _fmt(d["final"]),
               _fmt(d["max_v"]), _fmt(d["v_bound"]), _fmt(d["v_limit"]), _fmt(d["max_w"]),
               _fmt(d["w_bound"]), _fmt(d["w_limit"]), kind, viol]
        if exact:
            row += [_fmt(d["exact_deviation"], ".2g"), _fmt(d["exact_deviation_per_h"], ".2g")]
        row += [str(d["velocity_violations"]), _fmt(d["triggers"], ".1f")]
        rows.append(row)
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    notes = []
    if exact:
        notes.append("(2.10) is the exact error of the continuous-time closed loop, not an upper bound: "
                     "|e-(2.10)| = the largest deviation of the simulated ‖e‖ from it (the time "
                     "discretisation, first order in h), per h = |e-(2.10)| / h (m/s); no violations "
                     "are counted against it")
    if upper:
        notes.append("e violations: samples with ‖e‖ above the error upper bound beyond "
                     + _allowance_text(res, summ) + "; (N within): crossings of the bound inside it")
    else:
        notes.append("e violations: no error upper bound in force")
    vkind = registry.get(res.controller).velocity_bound_name
    if not vkind or res.v_bound is None:
        notes.append("v,w violations: no velocity bound in force")
    else:
        notes.append(f"v,w violations: samples above the velocity bounds {vkind}, which hold at every "
                     "sample (no integration involved): no allowance")
    notes.append("errors in m, velocities in m/s and rad/s")
    reasons = [f"{d['label']}: no error bound: {d['bound_reason']}"
               for d in summ if d["bound"] is None and d["bound_reason"]]
    return "\n".join(notes + lines + reasons)


def write_csv(res: SimResult, path: Path) -> None:
    """Write the per-sample CSV (columns :data:`CSV_COLUMNS`).

    ``bound`` is empty where no guarantee exists; for ``continuous`` without noise it holds the
    exact (2.10), not an upper bound, and ``allowance`` is then empty; above an upper bound
    ((3.8), (4.14)) ``allowance`` is ``SimResult.discretisation_allowance``: a sample violates the
    bound when ``e_norm > bound + allowance``.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        wr = csv.writer(fh)
        wr.writerow(CSV_COLUMNS)
        for i in range(res.trials):
            has_bound = res.bound is not None and bool(res.bound_valid[i])
            upper = has_bound and not bool(res.bound_exact[i])
            for s in range(res.steps):
                b = f"{res.bound[i, s]:.9g}" if has_bound and res.bound is not None else ""
                a = f"{res.discretisation_allowance[i, s]:.9g}" if upper else ""
                wr.writerow((i, f"{res.t[s]:.9g}", f"{res.zb[i, s, 0]:.9g}", f"{res.zb[i, s, 1]:.9g}",
                             f"{res.theta[i, s]:.9g}", f"{res.v[i, s]:.9g}", f"{res.w[i, s]:.9g}",
                             f"{res.e_norm[i, s]:.9g}", b, int(res.trigger[i, s]), a))


def _km_check(k: float, m: float, v_max: float, w_max: float, l: float, v_r_max: float) -> str:  # noqa: E741
    """One line on (2.18) for the summary."""
    try:
        km = control.admissible_km(v_max, w_max, l, v_r_max)
    except TrackingError as exc:
        return f"(2.18): {exc}"
    verdict = "ok" if m * k <= km * (1 + 1e-12) else "VIOLATED: the commands may exceed the limits"
    return (f"(2.18): m k = {m * k:g} vs min(v_max, l w_max) - v_r,max = {km:g} m/s: {verdict}")


def _estimator_params(args: argparse.Namespace) -> Optional[Dict[str, float]]:
    """``--estimator-param NAME=VALUE`` as a dictionary (ParameterError on a malformed one)."""
    if args.estimator is not None:
        from trajectory_tracking.estimators import registry as est_registry

        est_registry.get(args.estimator)
    out: Dict[str, float] = {}
    for item in args.estimator_param:
        name, sep, value = str(item).partition("=")
        require(bool(sep) and bool(name.strip()), "--estimator-param", f"needs NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ParameterError(f"--estimator-param: {name.strip()} must be a number,"
                                 f" got {value!r}") from None
    require(not out or args.estimator is not None, "--estimator-param", "needs --estimator")
    return out or None


def format_estimator(res: SimResult) -> str:
    """One line per group on the estimator: heading error RMS / max [rad], position error, counts."""
    import numpy as np

    th = res.extra["theta_est"]
    err = np.abs(np.angle(np.exp(1j * (res.theta - th))))
    lines = [f"estimator {res.extra['estimator']}: heading error |θ − θ̂| [rad], base-point error [m]"]
    counts = res.extra["estimator_counters"]
    for gi, label in enumerate(res.group_labels):
        rows = res.group == gi
        e = err[rows]
        pe = res.extra["est_position_error"][rows]
        c = ", ".join(f"{k} {int(v[rows].sum())}" for k, v in counts.items())
        lines.append(f"  {label}: heading RMS {np.sqrt(np.mean(e ** 2)):.4g} max {e.max():.4g};"
                     f" position RMS {np.sqrt(np.mean(pe ** 2)):.4g} max {pe.max():.4g}; {c}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> Tuple[SimResult, Dict[str, Any]]:
    """Run the simulation described by parsed arguments (raises TrackingError on bad input)."""
    from trajectory_tracking import trajectory as trajmod

    traj = trajmod.load(args.trajectory)
    name = Path(str(args.trajectory)).stem
    tb3 = name.endswith("_tb3")
    l = args.l if args.l is not None else (model.BURGER.l if tb3 else THESIS_L_M)  # noqa: E741
    v_max = args.v_max if args.v_max is not None else (model.BURGER.v_max if tb3 else THESIS_V_MAX_MPS)
    w_max = args.w_max if args.w_max is not None else (model.BURGER.w_max if tb3 else THESIS_W_MAX_RADPS)
    limits = model.RobotLimits(v_max=v_max, w_max=w_max, l=l)
    burger = args.model == "burger"
    bm = BurgerModelParams()  # config/burger_model.yaml's values (the code's declared defaults)
    noise_v = args.noise_v if args.noise_v is not None else (bm.noise_v_mps if burger else 0.0)
    noise_w = args.noise_w if args.noise_w is not None else (bm.noise_w_radps if burger else 0.0)
    noise = NoiseModel(a=noise_v, b=noise_w, model=args.noise_model, relative_to=args.noise_relative_to)
    eps, p = args.epsilon, args.p
    ctl = registry.get(args.controller)
    if ctl.measures.heading != "estimate" and args.estimator is None:
        delay = args.delay if args.delay is not None else args.delay_steps
        require(not delay, "--delay", f"only a controller with the heading estimate (3.6) has a heading delay"
                f" (got {delay} with --controller {args.controller})")
    own = {q.name: q.default for q in ctl.parameters if q.own_arg}  # the declared defaults (ε, p)
    eps = own["epsilon"] if eps is None and "epsilon" in own else eps
    p = own["p"] if p is None and "p" in own else p
    steps = len(traj) if args.dt is None else int(traj.duration / args.dt + 1e-9) + 1
    with Progress(steps, f"simulate {args.trials} trials",
                  quiet=args.quiet or args.trials < PROGRESS_MIN_TRIALS) as bar:
        res = simulate(traj, args.controller, l=l, k=args.k, m=args.m, dt=args.dt, start=args.start,
                       noise=noise, delay_steps=args.delay_steps, delay_s=args.delay, epsilon=eps, p=p,
                       trials=args.trials, seed=args.seed, integrator=args.integrator,
                       limits=(limits.v_max, limits.w_max), progress=lambda _done: bar.update(),
                       heading_source=args.heading_source, pose_drop=args.drop,
                       pose_estimator=args.estimator, pose_estimator_params=_estimator_params(args),
                       robot_model=args.model)
    info = {"trajectory": str(args.trajectory), "l": l, "v_max": v_max, "w_max": w_max,
            "km_check": _km_check(args.k, args.m, v_max, w_max, l, float(res.v_r.max()))
            if "k" in own else "",  # (2.18) is about the gains of (2.8)
            "epsilon": eps, "p": p}
    return res, info


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``simulate``; returns the exit status."""
    args = common.parse_args(build_parser(), argv)
    if args is None:
        return common.EXIT_BAD_INPUT
    try:
        res, info = run(args)
        if args.out is not None:
            write_csv(res, args.out)
        if args.plot is not None:
            from trajectory_tracking import plotting

            title = (f"{info['trajectory']}: {args.controller} (l = {info['l']:g} m, k = {args.k:g}, "
                     f"m = {args.m:g}, h = {res.params['h']:g} s)")
            plotting.plot_run(res, args.plot, title=title, epsilon=info["epsilon"])
    except common.INPUT_ERRORS as exc:
        return common.report(exc)
    if not args.quiet:
        robot = ", the calibrated Burger robot" if args.model == "burger" else ""
        print(f"{info['trajectory']}: {args.controller} controller{robot}, {res.integrator} integrator, "
              f"h = {res.params['h']:g} s, {res.steps} steps, {res.trials} trial(s), "
              f"l = {info['l']:g} m, k = {args.k:g}, m = {args.m:g}, noise: {res.params['noise'][0]}")
        print(format_summary(res))
        if "theta_est" in res.extra:
            print(format_estimator(res))
        if info["km_check"]:
            print(info["km_check"])
        if args.out is not None:
            print(f"wrote {args.out}")
        if args.plot is not None:
            print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
