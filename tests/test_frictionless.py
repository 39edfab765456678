"""The DEM against hard-sphere theory (fast): frictionless, cohesionless spheres poured into the
side-periodic cell settle near the random close packing of their own size classes (Farr-Groot,
`rcp:classes=`). The table with more seeds, a wider cell and size ratio 3.9 is
benchmarks/frictionless_check.py (docs/results/frictionless.csv)."""

import sys

import pytest
from conftest import ROOT

from packcli.dem.setup import class_sizes
from packcli.particles.rcp import MONOSIZED_RCP, rcp_fraction

sys.path.insert(0, str(ROOT / "benchmarks"))
from frictionless_check import NO_ROLLING, frictionless  # noqa: E402

pytestmark = pytest.mark.liggghts


# 8 diameters wide and tall: in a cell 6 wide the same spheres crystallised on the floor (bulk PF
# 0.694, measured), a cell commensurate with close-packed layers
WIDTH = 8.0


@pytest.fixture(scope="module")
def beds(dem_runs, dem_case):
    """The frictionless beds of one size (0:1) and of two (1:1), run side by side: mixture ->
    (result, the RCP of its size classes). Each must finish."""
    s = frictionless(dem_case.dem, WIDTH, WIDTH)
    changed = {k: getattr(s, k) for k in ("container", "container_diameters", "bed_height_diameters",
                                           "max_settle_time_s")}
    mixtures = ("0:1", "1:1")
    runs = dem_runs.many([("fill", m, dict(effects=NO_ROLLING, contact=s.contact, **changed)) for m in mixtures])
    for _, st in runs:
        assert st.ok, (st.failure, st.message)
    return {m: (st.result, rcp_fraction(*class_sizes(r.setup.classes, 1.0))) for m, (r, st) in zip(mixtures, runs)}


def test_frictionless_spheres_of_one_size_pack_near_rcp(beds):
    res, rcp = beds["0:1"]
    assert rcp == pytest.approx(MONOSIZED_RCP, abs=1e-3)
    assert 0.62 < res["bulk_pf"] < 0.655


def test_frictionless_bidisperse_spheres_pack_near_their_rcp(beds):
    mono, _ = beds["0:1"]
    res, rcp = beds["1:1"]
    assert abs(res["bulk_pf"] - rcp) < 0.015  # within 1.5 points of the same classes' RCP
    assert res["bulk_pf"] > mono["bulk_pf"]  # and denser than one size, as the RCP says
