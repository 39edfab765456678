import math

import numpy as np
import pytest

from packcli.analysis.repose import angle_of_repose


def _cone(theta_deg, R=20.0, n=60000, seed=2):
    rng = np.random.default_rng(seed)
    h0 = R * math.tan(math.radians(theta_deg))
    x, y, z = rng.uniform(-R, R, n), rng.uniform(-R, R, n), rng.uniform(0, h0, n)
    rho = np.hypot(x, y)
    keep = (rho < R) & (z + 0.5 <= h0 - rho * math.tan(math.radians(theta_deg)))
    return x[keep], y[keep], z[keep], np.full(keep.sum(), 0.5)


@pytest.mark.parametrize("theta", [30.0, 40.0])
def test_synthetic_cones(theta):
    x, y, z, r = _cone(theta)
    res = angle_of_repose(x, y, z, r, radius=20.0)
    assert res["repose_deg"] == pytest.approx(theta, abs=0.5)
    assert res["repose_r2"] > 0.99 and res["sectors_fitted"] == 4


def test_a_heap_with_a_crater_is_measured_on_its_outer_flank():
    # a 40 deg cone whose middle is dug out to a 30 deg funnel-shaped hollow (an adhesive heap
    # that rose around the orifice): the angle is the outer flank's, not a line through both sides
    x, y, z, r = _cone(40.0)
    rho = np.hypot(x, y)
    h0 = 20.0 * math.tan(math.radians(40.0))
    hollow = z + 0.5 > 0.35 * h0 + rho * math.tan(math.radians(30.0))
    res = angle_of_repose(x[~hollow], y[~hollow], z[~hollow], r[~hollow], radius=20.0)
    assert res["repose_deg"] == pytest.approx(40.0, abs=0.7) and res["repose_r2"] > 0.98
    assert res["heap_crest_radius"] > 3.0 and res["heap_axis_height"] < 0.7 * res["heap_height"]
    plain = angle_of_repose(*_cone(40.0), radius=20.0)
    assert plain["heap_crest_radius"] <= 1.0 and plain["heap_axis_height"] > 0.9 * plain["heap_height"]


def test_off_centre_heap_is_found_about_its_axis():
    x, y, z, r = _cone(35.0)
    res = angle_of_repose(x + 3.0, y - 2.0, z, r, center=(3.0, -2.0), radius=20.0)
    assert res["repose_deg"] == pytest.approx(35.0, abs=0.5)


def test_flat_bed_has_no_flank():
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-10, 10, 2000), rng.uniform(-10, 10, 2000)
    res = angle_of_repose(x, y, np.full(2000, 0.5), np.full(2000, 0.5), radius=10.0)
    assert abs(res["repose_deg"]) < 3 or math.isnan(res["repose_deg"])


def test_a_crooked_flank_that_every_sector_shares_is_no_exact_angle():
    """A heap's error is not only its sectors' spread (analysis/repose.py): a flank that bends the
    same way in every sector — sectors that agree — gives its angle only as well as a line fits
    it. Here a 35 deg cone whose flank is stepped into terraces 4 particle radii high: the fitted
    angle moves 4 deg off the cone's, which the sectors' spread (0.1 deg) would put 40 SE away
    and the heap's error (the fits', 1.6 deg) within 3."""
    x, y, z, r = _cone(35.0)
    surface = 20.0 * math.tan(math.radians(35.0)) - np.hypot(x, y) * math.tan(math.radians(35.0))
    keep = z + 0.5 <= np.floor(surface / 2.0) * 2.0  # every point under its terrace
    res = angle_of_repose(x[keep], y[keep], z[keep], r[keep], radius=20.0)
    off = abs(res["repose_deg"] - 35.0)
    assert off > 10 * res["repose_between_sectors_sem"]
    assert off < 3 * res["repose_sem"] and res["repose_sem"] == res["repose_fit_sem"]


def test_a_clean_cone_keeps_a_small_error():
    x, y, z, r = _cone(35.0)
    res = angle_of_repose(x, y, z, r, radius=20.0)
    assert res["repose_sem"] < 0.5
