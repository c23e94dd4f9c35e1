"""The estimators (estimators/): interface, registry, the EKF's consistency, delays, gate, drops."""

from __future__ import annotations

from typing import Dict, List, Optional, Tuple

import numpy as np
import pytest

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.estimators import registry
from trajectory_tracking.estimators.base import EstimatorSetup, Measurement, arc_step, base_point

L = 0.0476
H = 0.02
NEES_TRIALS = 400
NEES_STEPS = 300
NEES_QUANTILE_Z = 3.0  # the mean NEES within ±3 σ of its chi-square law (per checked time)
CHECK_EVERY = 25
OUTLIER_M = 0.5


def _world(T: int, S: int, seed: int, n_v: float, n_w: float, sigma_m: float
           ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A unicycle driven by a curvy command with uniform actuation noise (3.1), exact arcs.

    Returns the commands v, w ``(S,)``, the true poses ``(S, T, 3)`` and the measured base points
    ``(S, T, 2)`` (Gaussian noise ``sigma_m``) and the measured yaw ``(S, T)``.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(S) * H
    v = 0.15 + 0.05 * np.sin(0.7 * t)
    w = 1.2 * np.sin(0.9 * t)
    pose = np.zeros((S, T, 3))
    x, y, th = np.zeros(T), np.zeros(T), np.zeros(T)
    for s in range(S):
        pose[s] = np.stack((x, y, th), axis=-1)
        nv = rng.uniform(-n_v, n_v, T)
        nw = rng.uniform(-n_w, n_w, T)
        x, y, th = arc_step(x, y, th, v[s] + nv, w[s] + nw, H)
    zb = base_point(pose, L) + rng.normal(0.0, sigma_m, (S, T, 2)) if sigma_m > 0 else base_point(pose, L)
    yaw = pose[..., 2] + (rng.normal(0.0, 0.01, (S, T)))
    return v, w, pose, zb, yaw


def _start(name: str, T: int, pose0: np.ndarray, n_v: float = 0.01, n_w: float = 0.2,
           params: Optional[Dict[str, float]] = None):  # type: ignore[no-untyped-def]
    est = registry.get(name)
    p = est.resolve(params)
    return est.start(EstimatorSetup(T=T, l=L, pose0=pose0, t0=0.0, n_v_bar=np.full(T, n_v),
                                    n_w_bar=np.full(T, n_w), params=p))


EKF_EXACT = {"sigma_v_floor_mps": 0.0, "sigma_w_floor_radps": 0.0, "sigma_position_m": 0.002,
             "sigma0_position_m": 1e-4, "sigma0_heading_rad": 1e-4}


def test_registry_lists_every_estimator_once_and_names_the_choices() -> None:
    assert registry.NAMES == ("orientation", "two_points", "estimate", "ekf")
    with pytest.raises(ParameterError, match="ekf"):
        registry.get("kalman")
    with pytest.raises(ParameterError, match="gate_probability"):
        registry.get("ekf").resolve({"gate_probability": 2.0})
    with pytest.raises(ParameterError, match="no parameter"):
        registry.get("orientation").resolve({"gain": 1.0})


def test_ekf_is_consistent_nees_within_chi_square_bounds() -> None:
    n_v, n_w, sig = 0.01, 0.3, 0.002
    v, w, pose, zb, _ = _world(NEES_TRIALS, NEES_STEPS, 1, n_v, n_w, sig)
    run = _start("ekf", NEES_TRIALS, pose[0], n_v, n_w, EKF_EXACT)
    means: List[float] = []
    for s in range(NEES_STEPS):
        t = s * H
        if s > 0:
            run.update(t, Measurement(zb=zb[s]))
        mean, cov = run.query(t)
        assert cov is not None
        if s > 0 and s % CHECK_EVERY == 0:
            e = pose[s] - mean
            e[:, 2] = np.angle(np.exp(1j * e[:, 2]))
            nees = np.einsum("ti,ti->t", e, np.linalg.solve(cov, e[..., None])[..., 0])
            means.append(float(nees.mean()))
        run.command(t, v[s], w[s])
    # mean of N chi-square(3) variables: mean 3, standard deviation sqrt(6 / N)
    sd = np.sqrt(6.0 / NEES_TRIALS)
    assert all(abs(m - 3.0) <= NEES_QUANTILE_Z * sd for m in means), means


def _feed(run, v, w, zb, order: List[Tuple[int, int]], S: int):  # type: ignore[no-untyped-def]
    """Run the steps; ``order``: (arrival step, sample step) pairs."""
    by_arrival: Dict[int, List[int]] = {}
    for a, k in order:
        by_arrival.setdefault(a, []).append(k)
    for s in range(S):
        t = s * H
        for k in by_arrival.get(s, []):
            run.update(k * H, Measurement(zb=zb[k]))
        run.command(t, v[s], w[s])
    return run.query(S * H)


def test_a_late_sample_fused_at_its_stamp_equals_the_in_order_result() -> None:
    S = 60
    v, w, pose, zb, _ = _world(3, S, 2, 0.01, 0.3, 0.002)
    in_order = [(k, k) for k in range(1, S)]
    late = [(k, k) for k in range(1, S) if k != 20] + [(27, 20)]  # sample 20 arrives after 21..26
    a_mean, a_cov = _feed(_start("ekf", 3, pose[0]), v, w, zb, in_order, S)
    b_mean, b_cov = _feed(_start("ekf", 3, pose[0]), v, w, zb, late, S)
    np.testing.assert_allclose(b_mean, a_mean, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b_cov, a_cov, rtol=0, atol=1e-15)
    # fused as if fresh (at the arrival step) instead: a different filter
    fresh = [(k, k) for k in range(1, S) if k != 20]
    run = _start("ekf", 3, pose[0])
    c_mean, _ = _feed(run, v, w, zb, fresh, S)
    assert np.abs(c_mean - a_mean).max() > 1e-9


def test_a_sample_older_than_the_history_is_counted_not_used() -> None:
    S = 200
    v, w, pose, zb, _ = _world(2, S, 3, 0.01, 0.3, 0.002)
    run = _start("ekf", 2, pose[0], params={"history_s": 1.0})
    _feed(run, v, w, zb, [(k, k) for k in range(1, S)], S)
    before = run.query(S * H)
    run.update(0.5 * H * 10, Measurement(zb=zb[5]))
    assert list(run.counters["too_old"]) == [1, 1]
    np.testing.assert_array_equal(run.query(S * H)[0], before[0])


def test_the_gate_rejects_an_outlier_and_counts_it() -> None:
    S = 80
    v, w, pose, zb, _ = _world(2, S, 4, 0.01, 0.3, 0.002)
    bad = zb.copy()
    bad[40, 0, 0] += OUTLIER_M  # trial 0's sample 40 off by half a metre
    sig = {"sigma_position_m": 0.002}  # the world's
    ref = _start("ekf", 2, pose[0], params=sig)
    order = [(k, k) for k in range(1, S) if k != 40]
    r_mean, _ = _feed(ref, v, w, zb, order, S)
    run = _start("ekf", 2, pose[0], params=sig)
    m, _ = _feed(run, v, w, bad, [(k, k) for k in range(1, S)], S)
    assert list(run.counters["rejected_gate"]) == [1, 0]
    np.testing.assert_allclose(m[0], r_mean[0], atol=1e-12)  # as if it never came
    assert run.counters["fused"][0] == S - 2 and run.counters["fused"][1] == S - 1


def test_drops_count_and_widen_the_covariance() -> None:
    S = 50
    v, w, pose, zb, _ = _world(2, S, 5, 0.01, 0.3, 0.002)
    run = _start("ekf", 2, pose[0])
    for s in range(S):
        t = s * H
        if s > 0:
            run.update(t, Measurement(zb=zb[s], mask=np.array([True, s < 30])))
        run.command(t, v[s], w[s])
    _, cov = run.query(S * H)
    assert cov is not None
    assert run.counters["dropped"][1] == S - 30 and run.counters["dropped"][0] == 0
    assert cov[1, 2, 2] > cov[0, 2, 2] and np.trace(cov[1, :2, :2]) > 3 * np.trace(cov[0, :2, :2])


@pytest.mark.parametrize("name", registry.NAMES)
def test_vectorized_equals_the_per_trial_loop(name: str) -> None:
    T, S = 4, 70
    v, w, pose, zb, yaw = _world(T, S, 6, 0.01, 0.3, 0.002)
    zc = pose[..., :2] + np.random.default_rng(7).normal(0.0, 0.001, (S, T, 2))
    mask = np.random.default_rng(8).random((S, T)) > 0.3

    def go(rows: slice):  # type: ignore[no-untyped-def]
        n = rows.stop - rows.start
        run = _start(name, n, pose[0, rows])
        out = []
        for s in range(S):
            t = s * H
            if s >= 3:  # three steps late
                k = s - 3
                meas = Measurement(zb=zb[k, rows], yaw=yaw[k, rows], zc=zc[k, rows], mask=mask[k, rows])
                run.update(k * H, meas)
            out.append(run.query(t)[0])
            run.command(t, v[s], w[s])
        return np.stack(out)

    together = go(slice(0, T))
    alone = np.concatenate([go(slice(i, i + 1)) for i in range(T)], axis=1)
    np.testing.assert_allclose(together, alone, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", registry.NAMES)
def test_every_estimator_tracks_a_noiseless_robot_through_a_delay(name: str) -> None:
    T, S, d = 1, 150, 10
    v, w, pose, zb, _ = _world(T, S, 9, 0.0, 0.0, 0.0)
    yaw = pose[..., 2]
    run = _start(name, T, pose[0], 0.0, 0.0)
    worst = 0.0
    for s in range(S):
        t = s * H
        if s >= d:
            k = s - d
            run.update(k * H, Measurement(zb=zb[k], yaw=yaw[k], zc=pose[k, :, :2]))
        mean, _ = run.query(t)
        if s > 3 * d:
            worst = max(worst, float(np.abs(mean - pose[s]).max()))
        run.command(t, v[s], w[s])
    assert worst < (2e-3 if name == "estimate" else 1e-6), worst


SIM_TRIALS = 20
SIM_HEADING_RMS_RAD = 0.2  # every estimator under delay 0.3 s and 30 % drops, n = 1 (generous)


def _sim(est: Optional[str], **kw):  # type: ignore[no-untyped-def]
    from trajectory_tracking import model
    from trajectory_tracking import trajectory as tm
    from trajectory_tracking.noise import NoiseModel
    from trajectory_tracking.simulation import simulate

    b = model.BURGER
    nz = NoiseModel(a=0.2 * 0.22 / 5, b=1.0, relative_to="absolute")
    return simulate(tm.load("circle_tb3"), "robust", l=b.l, k=1.0, m=0.06, noise=nz, trials=SIM_TRIALS,
                    seed=3, limits=(b.v_max, b.w_max), clamp=True, pose_estimator=est, **kw)


def test_simulate_without_an_estimator_is_unchanged_and_has_no_estimator_extras() -> None:
    a = _sim(None, delay_s=0.1, pose_drop=0.3)
    assert "theta_est" not in a.extra


@pytest.mark.parametrize("name", registry.NAMES)
def test_simulate_feeds_every_estimator_late_dropped_poses(name: str) -> None:
    r = _sim(name, delay_s=[0.0, 0.3], pose_drop=[0.0, 0.3])
    th = r.extra["theta_est"]
    assert th.shape == r.theta.shape and np.all(np.isfinite(th))
    err = np.angle(np.exp(1j * (r.theta - th)))
    assert float(np.sqrt(np.mean(err[r.group == 1] ** 2))) < SIM_HEADING_RMS_RAD
    c = r.extra["estimator_counters"]
    assert int(c["fused"][r.group == 0].min()) > 0
    if name == "ekf":
        late = r.group == 1
        assert int(c["dropped"][late].sum()) > 0 and int(c["dropped"][~late].sum()) == 0
        assert np.all(np.isfinite(r.extra["theta_est_var"]))
    if name in ("orientation", "two_points"):  # no delay, no drop: the measured heading itself
        np.testing.assert_allclose(th[r.group == 0], r.theta[r.group == 0], atol=1e-12)


def test_compare_estimators_cells_and_specs() -> None:
    from trajectory_tracking import model
    from trajectory_tracking.estimator_compare import Cell, cells, parse_spec, run_estimator

    assert len(cells()) == 36  # Experiment 4's 3 noise levels x 4 delays x 3 drops
    spec = parse_spec("ekf:use_yaw=1:gate_probability=0.99")
    assert spec == ("ekf", {"use_yaw": 1.0, "gate_probability": 0.99})
    with pytest.raises(ParameterError):
        parse_spec("ekf:use_yaw")
    few = [Cell(1.0, 0.0, 0.0), Cell(1.0, 0.3, 0.3)]
    r = run_estimator("ekf", "circle_tb3", 1.0, few, 4, 0, model.BURGER)
    assert [row["cell"] for row in r["rows"]] == [c.label for c in few]
    for row in r["rows"]:
        assert 0.0 < row["heading_rms"] <= row["heading_max"] < 0.5
        assert 0.0 < row["rms"] <= row["max"] < 0.05
        assert 0.0 <= row["heading_within_assumption"] <= 1.0


def test_compare_estimators_tables() -> None:
    from trajectory_tracking.cli.compare_estimators import format_table, markdown_tables

    row = {"cell": "n=1 delay 0s drop 0%", "noise_n": 1.0, "delay_s": 0.0, "drop": 0.0,
           "heading_rms": 0.004, "heading_max": 0.02, "rms": 0.001, "max": 0.003,
           "heading_within_assumption": 0.5, "rejected_gate": 2}
    res = [{"trajectory": "circle_tb3", "spec": "ekf", "noise_n": 1.0, "rows": [row]}]
    assert "ekf" in format_table(res)
    md = markdown_tables(res)
    assert "| ekf | 4.0 (20) / 1.00 (3.0) |" in md


EXEC_FINAL_ERROR_M = 0.01


def _exec_run(est: str):  # type: ignore[no-untyped-def]
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from executor_sim import Sim, circle, make, start_pose

    traj = circle(duration=20.0)
    ex = make(traj=traj, estimator=est, noise_v_max_mps=0.01, noise_w_max_radps=0.05)
    sim = Sim(ex, start_pose(traj, dx=0.03, dth=0.1), delay=0.05, noise=(0.005, 0.03), mocap_hz=60)
    sim.run(25.0, until_state="finished")
    return ex, sim, traj


def test_executor_estimator_orientation_gives_the_heading_sources_commands() -> None:
    _, a, _ = _exec_run("")
    ex, b, _ = _exec_run("orientation")
    va = np.array([(c.v, c.w) for _, c in a.cmds])
    vb = np.array([(c.v, c.w) for _, c in b.cmds])
    assert va.shape == vb.shape
    np.testing.assert_allclose(vb, va, atol=1e-9)
    assert ex.estimate_cov is None
    assert "estimator" not in _exec_run("")[0].status(0.0)  # no estimator: the status as before
    assert ex.status(b.t)["estimate_sigma_x_m"] is None  # no covariance


def test_executor_runs_the_ekf_with_its_covariance() -> None:
    ex, sim, traj = _exec_run("ekf")
    assert ex.state == "finished"
    zr, zb = traj.xy[-1], sim.zb()
    assert np.hypot(zr[0] - zb[0], zr[1] - zb[1]) < EXEC_FINAL_ERROR_M
    assert ex.estimate_cov is not None and np.all(np.linalg.eigvalsh(ex.estimate_cov) > 0)
    assert int(ex._est_run.counters["fused"][0]) > 1000
    st = ex.status(sim.t)
    assert st["estimator"] == "ekf" and st["estimator_running"] and st["estimator_fused"] > 1000
    assert 0.0 < st["estimate_sigma_theta_rad"] < 0.2 and 0.0 < st["estimate_sigma_x_m"] < 0.01


def test_executor_runs_the_ekf_with_the_yaw_given_as_a_spec() -> None:
    ex, sim, traj = _exec_run("ekf:use_yaw=1:sigma_yaw_rad=0.005")
    assert ex.state == "finished" and ex._est_run.use_yaw
    zr, zb = traj.xy[-1], sim.zb()
    assert np.hypot(zr[0] - zb[0], zr[1] - zb[1]) < EXEC_FINAL_ERROR_M


def test_executor_estimator_parameter_names_the_choices() -> None:
    from trajectory_tracking.executor_params import ExecutorParams

    with pytest.raises(ParameterError, match=r"estimator.*ekf"):
        ExecutorParams.from_mapping({"estimator": "kalman"})
    with pytest.raises(ParameterError, match="gate_probability"):
        ExecutorParams.from_mapping({"estimator": "ekf:gate_probability=3"})
    with pytest.raises(ParameterError, match="two_points"):
        ExecutorParams.from_mapping({"estimator": "two_points"})  # needs heading_source two_points


def test_executor_gives_an_out_of_order_pose_to_the_ekf_at_its_stamp() -> None:
    import sys
    from pathlib import Path

    from trajectory_tracking.executor import Executor
    from trajectory_tracking.executor_params import ExecutorParams

    sys.path.insert(0, str(Path(__file__).parent))
    from executor_sim import circle

    traj = circle(duration=5.0)
    ex = Executor(ExecutorParams.from_mapping({"estimator": "ekf"}), traj)
    x0, y0 = float(traj.xy[0][0]), float(traj.xy[0][1])
    t = 1000.0
    for i in range(60):
        t = 1000.0 + i / 120.0
        if i % 2 == 0 and i != 30:
            ex.on_pose(t - 0.05, t, (x0, y0), 0.0)
        if i == 34:  # the pose of tick 30 comes after the one of tick 32
            ex.on_pose(1000.0 + 30 / 120.0 - 0.05, t, (x0, y0), 0.0)
        ex.command(t)
    assert ex.counters.rejected_out_of_order == 1
    run = ex._est_run
    assert run is not None
    # the first pose starts it; every other accepted one and the late one are fused or gated
    seen = int(run.counters["fused"][0] + run.counters["rejected_gate"][0])
    assert seen == ex.counters.poses_accepted
    assert ex.counters.internal_errors == 0


@pytest.mark.parametrize("dof,quantile", [(2, 13.815510557964274), (3, 16.26623619623813),
                                          (4, 18.46682695290317), (5, 20.515005652432873)])
def test_the_gate_is_the_chi_square_quantile(dof: int, quantile: float) -> None:
    from trajectory_tracking.estimators.ekf import gate_threshold

    assert gate_threshold(0.999, dof) == pytest.approx(quantile, rel=1e-9)


def test_the_covariance_ellipse_has_the_axes_and_angle_of_the_covariance() -> None:
    from trajectory_tracking.estimators.base import covariance_ellipse

    ang = 0.4
    R = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    cov = R @ np.diag([4e-4, 1e-4]) @ R.T
    a, b, th = covariance_ellipse(cov, 3.0)
    assert a == pytest.approx(0.06) and b == pytest.approx(0.03)
    assert np.angle(np.exp(2j * (th - ang))) == pytest.approx(0.0, abs=1e-9)  # an axis: modulo π


def test_simulate_cli_estimator_and_drop(capsys: pytest.CaptureFixture) -> None:
    from trajectory_tracking.cli import simulate as cli

    rc = cli.main(["--trajectory", "circle_tb3", "--controller", "robust", "--k", "1", "--m", "0.06",
                   "--noise-v", "0.005", "--noise-w", "0.5", "--delay", "0.1", "--drop", "0.3",
                   "--estimator", "ekf", "--estimator-param", "use_yaw=1", "--trials", "2"])
    out = capsys.readouterr().out
    assert rc == 0 and "estimator ekf: heading error" in out and "rejected_gate" in out
    assert cli.main(["--trajectory", "circle_tb3", "--estimator", "kalman"]) == 2
    assert cli.main(["--trajectory", "circle_tb3", "--estimator-param", "use_yaw=1"]) == 2
    assert "needs --estimator" in capsys.readouterr().err
