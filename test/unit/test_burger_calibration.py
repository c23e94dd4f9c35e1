"""The calibrated Burger model (config/burger_model.yaml's values) against the thesis' hardware run.

Replays the real run's loop (the logo at 0.05 m/s, k = 2, m = 0.1, 33.3 Hz) in robot_sim's engine
with the kinematic robot and with the calibrated model, and checks that the calibrated one is
closer to the real run: its base-point path nearer the real path sample by sample, by a
factor, and its RMS and max tracking error near the real run's. Skips, saying why, without the
thesis' data (TT_THESIS_DATA names its folder).
"""

from __future__ import annotations

import pytest
from thesis_data import thesis_file  # test/unit/thesis_data.py

from trajectory_tracking.burger_fit import load_run, validate
from trajectory_tracking.burger_model import BurgerModelParams

pytestmark = [pytest.mark.thesis_data, pytest.mark.slow]

PATH_FACTOR = 2.0
"""Noise-free: the calibrated path is at least this many times closer to the real one than the kinematic's."""
NOISY_PATH_FACTOR = 2.0
"""Each with its noise (robot_sim's default bounds, the fitted ones): the same, by this factor."""
ERROR_TOLERANCE = 0.25
"""The calibrated model's RMS and max errors (fitted noise) are within this fraction of the real run's."""


@pytest.fixture(scope="module")
def table():
    csv = thesis_file("hardware_results.csv")
    logo = thesis_file("logo.csv")
    hw, ref = load_run(str(csv), str(logo))
    return validate(ref, hw, BurgerModelParams(), seed=0)


@pytest.mark.parametrize("calibrated,kinematic,factor", [("burger_noise_free", "kinematic", PATH_FACTOR),
                                                         ("burger", "kinematic_noise", NOISY_PATH_FACTOR)])
def test_calibrated_path_is_closer_to_the_real_run(table, calibrated, kinematic, factor):
    kin, cal = table[kinematic]["path_distance"], table[calibrated]["path_distance"]
    print(f"MEASURED path distance to the real run: {kinematic} {kin * 100:.3f} cm, {calibrated} "
          f"{cal * 100:.3f} cm: {kin / cal:.2f}x")
    assert kin / cal >= factor


@pytest.mark.parametrize("stat", ["rms", "max"])
def test_calibrated_error_is_near_the_real_run(table, stat):
    real, cal = table["real"][stat], table["burger"][stat]
    print(f"MEASURED {stat} error: real {real * 100:.3f} cm, calibrated {cal * 100:.3f} cm, "
          f"kinematic {table['kinematic_noise'][stat] * 100:.3f} cm")
    assert abs(cal - real) <= ERROR_TOLERANCE * real
