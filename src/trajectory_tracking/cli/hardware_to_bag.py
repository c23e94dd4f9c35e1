"""``hardware_to_bag CSV OUT.bag``: a thesis hardware recording as a bag, for the same ``report``.

The thesis' hardware CSV (``hardware_results.csv`` of its data, not shipped here) has one row per
quantity and one column per sample: row 0 ``x`` [m], row 1 ``y`` [m] of the base point measured
by the OptiTrack, row 2 the heading [rad]. It has no time column: each sample is one step of
the thesis' ``charlotte_logo.py`` loop, which ran at h = 0.03 s (**33.3 Hz**, the default
``--rate-hz``) along the logo at 0.05 m/s with k = 2, m = 0.1 (the defaults of ``--k``,
``--m``), so its 5059 samples last 151.7 s. (It is not a 120 Hz or 194.5 Hz log of an
h = 0.08 s reference: at 0.03 s per sample the median step of 1.4 mm is the robot's 0.05 m/s.)
The run saw a fresh pose on 95 % of its steps, so its motion capture streamed at 33 Hz or more.

Written topics (bag time = ``header.stamp``, from ``--start-s``):

* ``/vrpn_client_node/zb/pose`` (geometry_msgs/PoseStamped, frame ``world``): the samples,
  heading as the orientation;
* ``/vrpn_client_node/zc/pose``: the centroid ``z_b − ℓ (cos θ, sin θ)`` (2.2), ``ℓ = --l``;
* with ``--trajectory``: ``/executor/reference`` (geometry_msgs/PointStamped) ``z_r`` sampled
  at the pose times from the trajectory's start (shifted by ``--trajectory-delay-s``), while
  the trajectory lasts;
* ``/executor/status`` (``trajectory_tracking/TrackingStatus``, latched) and
  ``/executor/status_json`` (std_msgs/String, the same dictionary as JSON), once, at the first
  sample, as the executor publishes them: state ``running``, reason saying the run was recorded
  on hardware (no executor), controller ``continuous``, heading source ``two_points``, ``k``,
  ``m`` (in both) and ``l_m``, ``epsilon_m`` when given (in the JSON), so ``report`` uses them.
  The transmissions used, which the CSV does not record, are ``null`` in the JSON (the typed
  message's counts are 0, which the reader takes as not counted then); its other numbers NaN
  ("not available").

The controller is ``continuous``, the state feedback (2.7) with the saturated gain (2.8) on the
measured heading: ``charlotte_logo.py`` took the heading from the two rigid bodies
(``atan2(z_b − z_c)``, the true heading), not from the direction of motion (3.6) that
``robust``'s (3.2) uses, and it streamed every pose (no triggers, so not ``intermittent``).

Exit status 0, or 2 with one ``error: ...`` line (unreadable CSV, NaN, bad arguments).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np

from trajectory_tracking import bagio
from trajectory_tracking.cli import common
from trajectory_tracking.cli.report import finite, positive
from trajectory_tracking.errors import TrackingError

#: Base-point offset of the thesis' hardware run (Experiment 2) [m].
HARDWARE_L_M = 0.0469

#: Loop step of the thesis' hardware run (``charlotte_logo.py``): one CSV sample per step [s].
HARDWARE_H_S = 0.03

#: Gains of the thesis' hardware run: k [1/s] and m [m].
HARDWARE_K = 2.0
HARDWARE_M = 0.1

#: The registry's controller of the thesis' hardware run: (2.7) on the measured heading (see above).
HARDWARE_CONTROLLER = "continuous"


class CsvError(TrackingError):
    """The hardware CSV is malformed."""


def load_hardware_csv(path: str) -> np.ndarray:
    """The thesis' hardware CSV as an array of shape (3, N): x [m], y [m], heading [rad].

    Raises:
        CsvError: missing file, not numbers, fewer than 3 rows or 2 samples, NaN/Inf.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            rows = [line.strip() for line in fh if line.strip() and not line.lstrip().startswith("#")]
    except OSError as exc:
        raise CsvError(f"{path}: {exc.strerror or exc}") from None
    data: List[List[float]] = []
    for i, line in enumerate(rows):
        try:
            data.append([float(v) for v in line.split(",")])
        except ValueError:
            raise CsvError(f"{path}: row {i + 1}: not comma-separated numbers") from None
    if len(data) < 3:
        raise CsvError(f"{path}: need 3 rows (x, y, heading), got {len(data)}")
    n = len(data[0])
    if any(len(r) != n for r in data[:3]):
        raise CsvError(
            f"{path}: rows 1-3 must have the same number of samples, got {[len(r) for r in data[:3]]}"
        )
    arr = np.asarray(data[:3], dtype=float)
    if n < 2:
        raise CsvError(f"{path}: need at least 2 samples, got {n}")
    bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=0))
    if bad.size:
        raise CsvError(
            f"{path}: sample {bad[0] + 1} (column {bad[0] + 1}) is not finite: {arr[:, bad[0]].tolist()}"
        )
    return arr


def hardware_status(
    source: str,
    rate_hz: float,
    l_m: float,
    k: Optional[float] = None,
    m: Optional[float] = None,
    epsilon_m: Optional[float] = None,
) -> Dict[str, Any]:
    """The status dictionary of a hardware recording (see the module docstring).

    Args:
        source: the CSV's file name (kept in ``source``).
        rate_hz: the rate the samples are read at [Hz] (``rate_hz_assumed``; not ``rate_hz``,
            the executor's command rate, which the CSV does not record).
        l_m: base-point offset ℓ [m].
        k: gain k [1/s] of (2.8); left out when ``None`` (as ``m`` and ``epsilon_m``).
        m: saturation radius m [m] of (2.8).
        epsilon_m: tolerance ε [m] for the report.
    """
    status: Dict[str, Any] = {
        "state": "running",
        "reason": f"recorded on hardware ({source}, converted by hardware_to_bag; no executor ran)",
        "controller": HARDWARE_CONTROLLER,
        "heading_source": "two_points",
        "l_m": l_m,
        "source": source,
        "rate_hz_assumed": rate_hz,
        "transmissions_used": None,
    }
    for key, val in (("k", k), ("m", m), ("epsilon_m", epsilon_m)):
        if val is not None:
            status[key] = val
    return status


def convert(
    csv_path: str,
    out: str,
    rate_hz: float = 1.0 / HARDWARE_H_S,
    start_s: float = 1.0,
    trajectory: Optional[str] = None,
    trajectory_delay_s: float = 0.0,
    l_m: float = HARDWARE_L_M,
    k: Optional[float] = None,
    m: Optional[float] = None,
    epsilon_m: Optional[float] = None,
    overwrite: bool = False,
) -> Dict[str, Any]:
    """Write the bag; see the module docstring.

    Returns:
        What was written: ``samples``, ``duration_s``, ``reference_samples``, ``path``.
    """
    arr = load_hardware_csv(csv_path)
    n = arr.shape[1]
    t = start_s + np.arange(n) / rate_hz
    traj = None
    if trajectory is not None:
        from trajectory_tracking.trajectory import load

        traj = load(trajectory)
    status = hardware_status(Path(csv_path).name, rate_hz, l_m, k, m, epsilon_m)
    n_ref = 0
    with bagio.BagWriter(out, overwrite=overwrite) as w:
        w.write_status(float(t[0]), status)
        w.write_string(bagio.STATUS_JSON, float(t[0]), json.dumps(status), latching=True)
        for i in range(n):
            x, y, th = (float(v) for v in arr[:, i])
            ti = float(t[i])
            w.write_pose(bagio.RAW_ZB, ti, x, y, th)
            w.write_pose(bagio.RAW_ZC, ti, x - l_m * math.cos(th), y - l_m * math.sin(th), th)
            if traj is not None:
                tau = ti - start_s - trajectory_delay_s + traj.t_start
                if traj.t_start <= tau <= traj.t_end:
                    zr = traj.sample(tau)
                    w.write_point(bagio.REFERENCE, ti, float(zr[0]), float(zr[1]))
                    n_ref += 1
    return {"path": out, "samples": n, "duration_s": float(t[-1] - t[0]), "reference_samples": n_ref}


def main(argv: Optional[List[str]] = None) -> int:
    """Run the command; see the module docstring."""
    ap = common.Parser(
        prog="hardware_to_bag",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "csv", help="hardware CSV: rows x, y, heading (e.g. the thesis' hardware_results.csv)"
    )
    ap.add_argument("out", help="the bag to write")
    ap.add_argument(
        "--rate-hz",
        type=positive,
        default=1.0 / HARDWARE_H_S,
        help=f"sample rate of the CSV [Hz] (default {1.0 / HARDWARE_H_S:.4g}: one sample per step of the"
        f" thesis'"
        f" {HARDWARE_H_S:g} s loop)",
    )
    ap.add_argument(
        "--start-s", type=positive, default=1.0, help="bag time of the first sample [s] (default 1)"
    )
    ap.add_argument("--trajectory", help="reference: a shipped trajectory name or a trajectory CSV (t,x,y)")
    ap.add_argument(
        "--trajectory-delay-s",
        type=finite,
        default=0.0,
        help="the reference starts this long after the first sample [s] (default 0)",
    )
    ap.add_argument(
        "--l",
        type=positive,
        default=HARDWARE_L_M,
        help=f"base-point offset ℓ [m] (default {HARDWARE_L_M}, the thesis' hardware run)",
    )
    ap.add_argument("--k", type=positive, default=HARDWARE_K,
                    help=f"gain k used on the robot (stored in the status; default {HARDWARE_K:g}, the"
                    " thesis' run)")
    ap.add_argument("--m", type=positive, default=HARDWARE_M,
                    help=f"saturation m used on the robot (stored in the status; default {HARDWARE_M:g})")
    ap.add_argument("--epsilon", type=positive, help="ε [m] for the report (stored in the status)")
    ap.add_argument("--overwrite", action="store_true", help="replace OUT if it exists")
    args = common.parse_args(ap, argv)
    if args is None:
        return common.EXIT_BAD_INPUT
    try:
        info = convert(
            args.csv,
            args.out,
            rate_hz=args.rate_hz,
            start_s=args.start_s,
            trajectory=args.trajectory,
            trajectory_delay_s=args.trajectory_delay_s,
            l_m=args.l,
            k=args.k,
            m=args.m,
            epsilon_m=args.epsilon,
            overwrite=args.overwrite,
        )
    except common.INPUT_ERRORS as exc:
        return common.report(exc)
    print(
        f"hardware_to_bag: {info['samples']} samples at {args.rate_hz:.4g} Hz (one per step of the loop) = "
        f"{info['duration_s']:.1f} s, reference samples {info['reference_samples']} "
        f"-> {info['path']}"
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
