#!/usr/bin/env python3
"""Hand-made mutation testing of the core: do the unit tests fail when an equation or a guard is wrong?

Each mutant replaces one snippet of one file of ``src/trajectory_tracking`` (the snippet must
occur exactly once: a stale mutant is an error, not a survivor). Mutants are applied one at a
time to a *temporary copy* of the package, never to the working tree, and the relevant unit test
files run with that copy first on the import path (pytest's ``pythonpath`` option pointed at it,
``PYTHONPATH`` too, no bytecode written), so other people can run the tests from the tree
meanwhile. A mutant is *killed* when its tests fail (or time out), *survives* when they pass.

Before the mutants: a baseline run of every selected test file on the unmutated copy (must
pass) and a canary mutant that breaks the package's import (must be killed: proves the copy is
the one imported).

Usage (inside ./rosenv: some tests need rospy): ``make mutants`` or
``python tools/mutants.py [--only ID ...] [--list] [--check] [--markdown] [--timeout S]``
(``--check``: only that every snippet is found once, no test runs).
Exit status 1 when a safety-guard mutant survives or the kill ratio is under 95 %.
"""

# ruff: noqa: E501  (the mutant table reads best one mutant per line or two)
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "src" / "trajectory_tracking"
MIN_RATIO = 0.95

EX = "test/unit/test_executor.py"
EXI = "test/unit/test_executor_intermittent.py"
EXO = "test/unit/test_executor_outputs.py"
CTL = "test/unit/test_control.py"
MOD = "test/unit/test_model.py"
ROB = "test/unit/test_robust.py"
INT = "test/unit/test_intermittent.py"
GUA = "test/unit/test_guarantees.py"
TICK = "test/unit/test_tick_schedule.py"
REP = "test/unit/test_report.py"
CLK = "test/unit/test_clock_coherence.py"
GATES = "test/unit/test_gates.py"
LIVE = "test/unit/test_liveness.py"


@dataclass(frozen=True)
class Mutant:
    """One mutant.

    Attributes:
        ident: short name.
        file: path under ``src/trajectory_tracking``.
        original: the snippet replaced (must occur exactly once).
        replacement: what replaces it.
        tests: pytest arguments (files or node ids, relative to the repository).
        safety: a safety guard (watchdog, clamp, NaN, order, rate, stop): must be killed.
        what: what the mutant breaks (for the table).
    """

    ident: str
    file: str
    original: str
    replacement: str
    tests: Tuple[str, ...]
    safety: bool
    what: str


def M(ident: str, file: str, original: str, replacement: str, tests: Sequence[str], safety: bool,
      what: str) -> Mutant:
    """Shorthand for :class:`Mutant` (the table below)."""
    return Mutant(ident, file, original, replacement, tuple(tests), safety, what)


MUTANTS: List[Mutant] = [
    # ------------------------------------------------------------------ Chapter 2: control.py
    M("2.7-sign", "control.py", "u = np.asarray(zr_dot, dtype=float) + saturated_gain(e, k, m)",
      "u = np.asarray(zr_dot, dtype=float) - saturated_gain(e, k, m)", (CTL, GUA), False,
      "(2.7) feedback sign"),
    M("2.8-nosat", "control.py", "factor = np.where(sat, m / np.where(sat, n, 1.0), 1.0)",
      "factor = np.where(sat, 1.0, 1.0)", (CTL, GUA), False, "(2.8) saturation removed"),
    M("2.8-ineq", "control.py", "sat = n > m", "sat = n < m", (CTL, GUA), False, "(2.8) saturation test inverted"),
    M("2.10-tstar", "control.py", "return np.maximum(e0 - m, 0.0)[()] / (m * k)",
      "return np.maximum(e0 - m, 0.0)[()] / k", (CTL, GUA), False, "(2.10) t* without m"),
    M("2.15-minmax", "control.py", "fb = np.minimum(m, en)", "fb = np.maximum(m, en)", (CTL, GUA), False,
      "(2.15) min -> max"),
    M("2.18-cap", "control.py", "cap = min(v_max, l * w_max)", "cap = max(v_max, l * w_max)", (CTL, EX), False,
      "(2.18) min -> max (gains too large)"),
    # ------------------------------------------------------------------ model.py
    M("J-inv-sign", "model.py", "return c * x + s * y, (c * y - s * x) / l",
      "return c * x + s * y, (c * y + s * x) / l", (MOD, CTL), False, "J(θ)⁻¹ sign"),
    M("clamp-v", "model.py",
      "va = np.clip(np.where(np.isfinite(va), va, 0.0), -limits.v_max, limits.v_max)",
      "va = np.where(np.isfinite(va), va, 0.0)", (MOD, EX), True, "v clamp removed"),
    M("clamp-w", "model.py",
      "wa = np.clip(np.where(np.isfinite(wa), wa, 0.0), -limits.w_max, limits.w_max)",
      "wa = np.where(np.isfinite(wa), wa, 0.0)", (MOD, EX), True, "w clamp removed"),
    M("clamp-v-half", "model.py",
      "va = np.clip(np.where(np.isfinite(va), va, 0.0), -limits.v_max, limits.v_max)",
      "va = np.clip(np.where(np.isfinite(va), va, 0.0), -2 * limits.v_max, limits.v_max)", (MOD, EX), True,
      "v clamp one-sided (reverse 2 v_max)"),
    M("clamp-nan-v", "model.py",
      "va = np.clip(np.where(np.isfinite(va), va, 0.0), -limits.v_max, limits.v_max)",
      "va = np.clip(va, -limits.v_max, limits.v_max)", (MOD, EX), True, "NaN v passes the clamp"),
    M("clamp-nan-w", "model.py",
      "wa = np.clip(np.where(np.isfinite(wa), wa, 0.0), -limits.w_max, limits.w_max)",
      "wa = np.clip(wa, -limits.w_max, limits.w_max)", (MOD, EX), True, "NaN w passes the clamp"),
    # ------------------------------------------------------------------ Chapter 3: robust.py
    M("3.8-4sin2", "robust.py", "c2 = (4.0 * self.v_r_max**2 / alpha**2)", "c2 = (2.0 * self.v_r_max**2 / alpha**2)",
      (ROB, GUA), False, "(3.8) 4 sin² -> 2 sin² (the thesis' misprint)"),
    M("3.8-half-angle", "robust.py", "math.sin(self.theta_e_max / 2.0) ** 2", "math.sin(self.theta_e_max) ** 2",
      (ROB, GUA), False, "(3.8) sin²(θ/2) -> sin²(θ)"),
    M("3.8-alpha", "robust.py", "c2 = (4.0 * self.v_r_max**2 / alpha**2)", "c2 = (4.0 * self.v_r_max**2 / alpha)",
      (ROB, GUA), False, "(3.8) α² -> α"),
    M("3.8-vr2", "robust.py", "c2 = (4.0 * self.v_r_max**2 / alpha**2)", "c2 = (4.0 * self.v_r_max / alpha**2)",
      (ROB, GUA), False, "(3.8) v_r² -> v_r"),
    M("3.10-eta", "robust.py", "eta = self.n_v_max**2 + self.l**2 * self.n_w_max**2",
      "eta = self.n_v_max**2 + self.l * self.n_w_max**2", (ROB, GUA), False, "(3.10) l² -> l"),
    M("3.3-half", "robust.py", "return delta_s * n_w_max", "return 0.5 * delta_s * n_w_max", (ROB, GUA), False,
      "(3.3) heading-error bound halved"),
    # ------------------------------------------------------------------ Chapter 4: intermittent.py
    M("4.22-case", "intermittent.py", "case1 = ek > self.epsilon", "case1 = ek < self.epsilon", (INT, GUA), False,
      "trigger inequality ‖e‖ > ε inverted"),
    M("4.18-min", "intermittent.py", "tau = np.where(pos, b1a / (2.0 * np.where(pos, b2a, 1.0)), np.inf)",
      "tau = np.where(pos, b1a / (np.where(pos, b2a, 1.0)), np.inf)", (INT, GUA), False,
      "(4.18) minimiser b₁/(2b₂) -> b₁/b₂"),
    M("4.15-b1", "intermittent.py", "b1 = eta1 * (1.0 - pk) / pk", "b1 = eta1 * (1.0 + pk) / pk", (INT, GUA), False,
      "(4.15) b₁ sign"),
    M("4.16-tf", "intermittent.py", "np.asarray(p_k, dtype=float) * np.asarray(e_k) / eta1)[()]",
      "np.asarray(p_k, dtype=float) * np.asarray(e_k) / (2.0 * eta1))[()]", (INT, GUA), False, "(4.16) t_f halved"),
    M("4.20-decrease", "intermittent.py", "(2.0 * n_w_max * (v_r * pk * pk + eta1 * pk))",
      "(1.0 * n_w_max * (v_r * pk * pk + eta1 * pk))", (INT, GUA), False, "(4.20) decrease doubled"),
    M("4.22-disc", "intermittent.py", "disc = np.maximum(b1a * b1a - 4.0 * b2a * (ek - epsilon), 0.0)",
      "disc = np.maximum(b1a * b1a + 4.0 * b2a * (ek - epsilon), 0.0)", (INT, GUA), False,
      "(4.22) discriminant sign"),
    M("lemma9-N-1", "intermittent.py", "return max(1, math.ceil(q * (1.0 - CEIL_RTOL)))",
      "return max(1, math.ceil(q * (1.0 - CEIL_RTOL)) - 1)", (INT, GUA), False, "Lemma 9: N − 1"),
    M("lemma9-N+1", "intermittent.py", "return max(1, math.ceil(q * (1.0 - CEIL_RTOL)))",
      "return max(1, math.ceil(q * (1.0 - CEIL_RTOL)) + 1)", (INT, GUA), False, "Lemma 9: N + 1"),
    M("lemma9-factor2", "intermittent.py", "q = 2.0 * n_w_max * (v_r * p_bar**2 + eta1 * p_bar)",
      "q = 1.0 * n_w_max * (v_r * p_bar**2 + eta1 * p_bar)", (INT, GUA), False, "Lemma 9: N halved"),
    M("4.25-sign", "intermittent.py", "vb = np.asarray(v_r, dtype=float) + eta1 / p_bar",
      "vb = np.asarray(v_r, dtype=float) - eta1 / p_bar", (INT, GUA), False, "(4.25) bound sign"),
    M("pk-cap", "intermittent.py", "return np.minimum(np.asarray(p_min, dtype=float) + p, P_CAP)[()]",
      "return np.maximum(np.asarray(p_min, dtype=float) + p, P_CAP)[()]", (INT, GUA), False,
      "p_k cap min -> max"),
    M("4.7-after-tf", "intermittent.py", "active = (span > 0.0) & (tt <= tf)", "active = (span > 0.0)",
      (INT, GUA), False, "(4.7) u kept on after t_f"),
    # ------------------------------------------------------------------ executor.py: guards
    M("stale-2x", "executor_watchdog.py", "if age > p.pose_timeout_s:", "if age > 2 * p.pose_timeout_s:", (EX,), True,
      "closed-loop stale-pose watchdog doubled"),
    M("stale-off", "executor_watchdog.py", "if age > p.pose_timeout_s:", "if False and age > p.pose_timeout_s:", (EX,), True,
      "closed-loop stale-pose watchdog disabled"),
    M("stale->=", "executor_watchdog.py", "if age > p.pose_timeout_s:", "if age >= p.pose_timeout_s:", (EX,), True,
      "closed-loop watchdog > -> >= (one tick early)"),
    M("noanswer-2x", "executor_watchdog.py", "and now - self._awaiting_since > p.pose_timeout_s and",
      "and now - self._awaiting_since > 2 * p.pose_timeout_s and", (EXI,), True,
      "intermittent no-answer watchdog doubled"),
    M("noanswer-off", "executor_watchdog.py", "and now - self._awaiting_since > p.pose_timeout_s and",
      "and False and", (EXI,), True, "intermittent no-answer watchdog disabled"),
    M("noanswer->=", "executor_watchdog.py", "and now - self._awaiting_since > p.pose_timeout_s and",
      "and now - self._awaiting_since >= p.pose_timeout_s and", (EXI,), True,
      "intermittent watchdog > -> >= (one tick early)"),
    M("request-lead", "executor_control.py", "elif now >= self._plan.t_next - p.request_lead_s:",
      "elif now >= self._plan.t_next + p.request_lead_s:", (EXI,), False, "request_lead_s: t_next + lead"),
    M("nan-pose", "executor_heading.py", "        if not finite:\n            self.counters.rejected_nonfinite += 1",
      "        if False:\n            self.counters.rejected_nonfinite += 1", (EX,), True, "non-finite poses accepted"),
    M("order-same", "executor_heading.py", "if self._pose is not None and stamp_s <= self._pose.stamp:",
      "if self._pose is not None and stamp_s < self._pose.stamp:", (EX,), True, "same-stamp pose accepted"),
    M("order-off", "executor_heading.py", "if self._pose is not None and stamp_s <= self._pose.stamp:",
      "if False:", (EX,), True, "out-of-order poses accepted"),
    M("future-off", "executor_heading.py", "if stamp_s > now_s + FUTURE_TOLERANCE_S:", "if False:", (EX,), True,
      "future-stamped poses accepted"),
    M("final-clamp", "executor.py", "vc, wc = clamp_command(v, w, self.limits)", "vc, wc = v, w", (EX,), True,
      "the executor's final clamp removed"),
    M("clock-nan", "executor.py", "if not math.isfinite(now_s):\n            return",
      "if False:\n            return", (EX,), True, "non-finite clock not stopped"),
    M("clock-back", "clock_coherence.py", "if last_s is None or now_s >= last_s - ignore_s:",
      "if True:", (EX, CLK), True, "clock moving backwards ignored"),
    M("clock-hold-all", "clock_coherence.py", "return (HOLD if back <= hold_s else RESET), back",
      "return HOLD, back", (EX, CLK), True, "a large backward step held instead of reset"),
    M("end-zero", "executor.py", "if self._tau >= seg_end:", "if self._tau >= seg_end + 1.0:", (EX,), True,
      "end of trajectory: no zero for 1 s"),
    M("arc-sign", "heading_sources.py", "y - r * (math.cos(th1) - math.cos(th)), th1",
      "y + r * (math.cos(th1) - math.cos(th)), th1", (EX,), False, "age compensation: arc sign"),
    M("summary-rms", "executor_record.py", "float(np.sqrt(np.mean(errs ** 2))) if errs.size else None",
      "float(np.mean(np.abs(errs))) if errs.size else None", (EX, REP), False, "executor summary RMS -> mean"),
    # ------------------------------------------------------------------ tick_schedule.py: the rate
    M("tick-period", "tick_schedule.py", "self.deadline = now + self.params.period_s",
      "self.deadline = now + 2 * self.params.period_s", (TICK,), True, "first tick two periods late"),
    M("tick-burst", "tick_schedule.py", "soonest = self.last_tick + p.period_s - p.catchup_margin_s",
      "soonest = self.last_tick + p.period_s - 2 * p.catchup_margin_s", (TICK,), True,
      "catch-up periods shorter than T − margin (burst)"),
    M("tick-long", "tick_schedule.py",
      "return min(max(self.deadline, soonest), self.last_tick + p.period_s + p.catchup_margin_s)",
      "return max(self.deadline, soonest)", (TICK,), True, "no longest period (T + margin)"),
    M("rate-cap-off", "tick_schedule.py", "        if len(self.recent) < self.params.max_ticks:\n            return -math.inf",
      "        if True:\n            return -math.inf", (TICK,), True, "no hard rate cap (any 1 s window)"),
    M("pull-in-ahead", "tick_schedule.py", "or self.ahead_s > ON_GRID_TOLERANCE_S:",
      "or self.ahead_s > 1.0:", (TICK,), True, "pull-ins granted ahead of the grid (rate follows poses)"),
    # ------------------------------------------------------------------ gates.py, liveness.py
    M("gate-frame-off", "gates.py", "if frame_id is None or not want or frame_id == want:",
      "if True:", (GATES,), True, "frame gate off"),
    M("gate-arena-off", "gates.py", "if bool(outside_arena(zb, p.box)):", "if False:", (GATES,), True,
      "arena gate off"),
    M("liveness-off", "liveness.py", "if not self.dead and silent > self.timeout_s:", "if False:",
      (LIVE, EX), True, "heartbeat/odom watchdog never fires"),
    M("liveness->=", "liveness.py", "if not self.dead and silent > self.timeout_s:",
      "if not self.dead and silent >= self.timeout_s:", (LIVE, EX), True,
      "heartbeat/odom watchdog fires at the timeout, not after it"),
    # ------------------------------------------------------------------ the node module's import
    M("node-import", "nodes/executor.py", "from __future__ import annotations\n",
      "from __future__ import annotations\nimport trajectory_tracking.no_such_module  # noqa\n", (EXO,), False,
      "the executor node module does not import (was: 6 tests skipped)"),
    # ------------------------------------------------------------------ report.py
    M("report-rms", "report.py", '"rms_error_m": float(np.sqrt(np.mean(err**2))),',
      '"rms_error_m": float(np.mean(np.abs(err))),', (REP,), False, "the report's RMS -> mean |e|"),
]

CANARY = M("canary", "__init__.py", "", "raise ImportError('mutation canary')\n", (), True, "")


def stale_targets(mutants: Sequence[Mutant] = MUTANTS, pkg: Path = PKG) -> List[str]:
    """Each mutant whose snippet does not occur exactly once in its file, or whose test file is missing.

    Returns one line per problem (empty: every target is found); cheap, no test runs.
    """
    problems = []
    for mu in mutants:
        path = pkg / mu.file
        if not path.is_file():
            problems.append(f"{mu.ident}: no file {mu.file}")
            continue
        n = path.read_text(encoding="utf-8").count(mu.original)
        if n != 1:
            problems.append(f"{mu.ident}: the snippet occurs {n} times in {mu.file} (must be once): {mu.original!r}")
        for t in mu.tests:
            if not (ROOT / t.split("::")[0]).is_file():
                problems.append(f"{mu.ident}: no test file {t.split('::')[0]}")
    return problems


def run_tests(src_root: Path, tests: Sequence[str], timeout_s: float) -> Tuple[str, str, float]:
    """Run pytest on ``tests`` with ``src_root`` first on the path; returns (outcome, detail, seconds).

    outcome: ``pass``, ``fail`` or ``timeout``; detail: the first failing test.
    """
    env = dict(os.environ)
    env["PYTHONPATH"] = str(src_root) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.setdefault("MPLBACKEND", "Agg")
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-rfE", "-p", "no:cacheprovider",
           "-o", f"pythonpath={src_root}", *tests]
    t0 = time.monotonic()
    try:
        proc = subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return "timeout", f"> {timeout_s:g} s", time.monotonic() - t0
    dt = time.monotonic() - t0
    if proc.returncode == 0:
        return "pass", "", dt
    m = re.search(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, re.M)
    detail = m.group(1) if m else proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else "?"
    return "fail", detail, dt


def apply(copy_pkg: Path, mutant: Mutant, originals: Dict[str, str]) -> None:
    """Write the mutated file into the copy (the original text is in ``originals``)."""
    text = originals[mutant.file]
    if mutant is CANARY:
        new = mutant.replacement + text
    else:
        n = text.count(mutant.original)
        if n != 1:
            raise SystemExit(f"mutant {mutant.ident}: the snippet occurs {n} times in {mutant.file} "
                             f"(must be exactly once: update the mutant)\n  {mutant.original!r}")
        new = text.replace(mutant.original, mutant.replacement)
    (copy_pkg / mutant.file).write_text(new, encoding="utf-8")


def restore(copy_pkg: Path, mutant: Mutant, originals: Dict[str, str]) -> None:
    """Put the original file back into the copy."""
    (copy_pkg / mutant.file).write_text(originals[mutant.file], encoding="utf-8")


def markdown(rows: List[Tuple[Mutant, str, str, float]]) -> str:
    """The result table in Markdown (docs/TESTING.md)."""
    out = ["| mutant | file | what | guard | result | killed by | s |", "|---|---|---|---|---|---|---|"]
    for mu, outcome, detail, dt in rows:
        res = "survived" if outcome == "pass" else ("killed (timeout)" if outcome == "timeout" else "killed")
        by = detail.replace("test/unit/", "").replace("|", "\\|")
        what = mu.what.replace("|", "\\|")
        out.append(f"| `{mu.ident}` | {mu.file} | {what} | {'safety' if mu.safety else 'core'} | {res} | "
                   f"{by} | {dt:.0f} |")
    return "\n".join(out)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the mutants; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", default=None, help="run only these mutant ids")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--check", action="store_true",
                    help="only check that every snippet occurs once in its file and the test files exist")
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown too")
    ap.add_argument("--timeout", type=float, default=600.0, help="per mutant [s] (a timeout kills it)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the baseline and canary runs")
    ap.add_argument("--tests", nargs="+", default=None,
                    help="pytest arguments instead of each mutant's own (e.g. one test, to show it kills it)")
    args = ap.parse_args(argv)
    mutants = [mu for mu in MUTANTS if args.only is None or mu.ident in args.only]
    if args.only is not None and len(mutants) != len(set(args.only)):
        known = {mu.ident for mu in MUTANTS}
        raise SystemExit(f"unknown mutant(s): {sorted(set(args.only) - known)}")
    if args.check:
        problems = stale_targets(mutants)
        for line in problems:
            print(line)
        print(f"{len(mutants)} mutants: {len(problems) or 'no'} stale target(s)")
        return 1 if problems else 0
    if args.list:
        for mu in mutants:
            print(f"{mu.ident:16s} {'safety' if mu.safety else 'core  '} {mu.file:18s} {mu.what}  [{' '.join(mu.tests)}]")
        return 0
    with tempfile.TemporaryDirectory(prefix="tt_mutants_") as tmp:
        src_root = Path(tmp) / "src"
        copy_pkg = src_root / "trajectory_tracking"
        shutil.copytree(PKG, copy_pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        originals = {mu.file: (PKG / mu.file).read_text(encoding="utf-8") for mu in [*mutants, CANARY]}
        for mu in mutants:  # every snippet must be there before anything runs
            if originals[mu.file].count(mu.original) != 1:
                apply(copy_pkg, mu, originals)  # raises with the count
        if args.tests:
            mutants = [Mutant(mu.ident, mu.file, mu.original, mu.replacement, tuple(args.tests), mu.safety, mu.what)
                       for mu in mutants]
        files = sorted({t.split("::")[0] for mu in mutants for t in mu.tests})
        if not args.no_baseline:
            outcome, detail, dt = run_tests(src_root, files, args.timeout * 3)
            print(f"baseline (unmutated copy, {len(files)} files): {outcome} {detail} ({dt:.0f} s)", flush=True)
            if outcome != "pass":
                print("the baseline fails: fix the tests first", file=sys.stderr)
                return 2
            apply(copy_pkg, CANARY, originals)
            outcome, detail, dt = run_tests(src_root, files[:1], args.timeout)
            restore(copy_pkg, CANARY, originals)
            if outcome == "pass":
                print("the canary (broken import of the copy) survived: the copy is not what the tests import",
                      file=sys.stderr)
                return 2
            print(f"canary (the copy's import broken): killed ({dt:.0f} s)", flush=True)
        rows: List[Tuple[Mutant, str, str, float]] = []
        for mu in mutants:
            apply(copy_pkg, mu, originals)
            try:
                outcome, detail, dt = run_tests(src_root, mu.tests, args.timeout)
            finally:
                restore(copy_pkg, mu, originals)
            rows.append((mu, outcome, detail, dt))
            state = "SURVIVED" if outcome == "pass" else "killed"
            print(f"{mu.ident:16s} {'safety' if mu.safety else 'core  '} {state:8s} {dt:6.1f} s  {detail}",
                  flush=True)
    killed = [r for r in rows if r[1] != "pass"]
    survivors = [r[0] for r in rows if r[1] == "pass"]
    ratio = len(killed) / len(rows) if rows else 1.0
    safety_surv = [mu for mu in survivors if mu.safety]
    if args.markdown:
        print()
        print(markdown(rows))
    print()
    print(f"mutants: {len(rows)}, killed {len(killed)}, survived {len(survivors)}: kill ratio {100 * ratio:.1f} % "
          f"(required {100 * MIN_RATIO:.0f} %, every safety-guard mutant killed)")
    if survivors:
        print("survivors: " + ", ".join(f"{mu.ident} ({'SAFETY' if mu.safety else 'core'}: {mu.what})"
                                        for mu in survivors))
    # the working tree was never touched: say so if it somehow differs from what was copied
    for f in sorted({mu.file for mu in mutants}):
        if (PKG / f).read_text(encoding="utf-8") != originals[f]:
            print(f"note: src/trajectory_tracking/{f} changed in the tree during the run (someone edited it)")
    return 1 if safety_surv or ratio < MIN_RATIO else 0


if __name__ == "__main__":
    sys.exit(main())
