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


def test_off_centre_heap_is_found_about_its_axis():
    x, y, z, r = _cone(35.0)
    res = angle_of_repose(x + 3.0, y - 2.0, z, r, center=(3.0, -2.0), radius=20.0)
    assert res["repose_deg"] == pytest.approx(35.0, abs=0.5)


def test_flat_bed_has_no_flank():
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-10, 10, 2000), rng.uniform(-10, 10, 2000)
    res = angle_of_repose(x, y, np.full(2000, 0.5), np.full(2000, 0.5), radius=10.0)
    assert abs(res["repose_deg"]) < 3 or math.isnan(res["repose_deg"])
