"""The Farr-Groot random-close-packing algorithm (particles/rcp.py) and the ``rcp`` model held to
the published numbers and hard-sphere limits (values and sources: shared/packing-notes.md)."""

import numpy as np
import pytest
from conftest import PAPER_CASE

from packcli.case.loader import load_case
from packcli.errors import InputError
from packcli.models.registry import parse_model
from packcli.particles.psd import LogNormal, Monodisperse
from packcli.particles.rcp import (
    MONOSIZED_RCP,
    mixture_grid,
    number_grid,
    rcp_fraction,
    rod_lengths,
)

S_SIGMA = 0.634  # the paper's S powder, log-normal fitted to D10/D50/D90 (packing-notes)


def bidisperse(ratio, fine_volume_fraction, rods=20000):
    """Equal spheres per class: coarse diameter 1, fine 1/ratio, by solid volume."""
    x = fine_volume_fraction
    return rcp_fraction([1.0, 1.0 / ratio], [1.0 - x, x * ratio**3], rods)


def best_bidisperse(ratio):
    xs = np.linspace(0.05, 0.60, 56)
    phis = [bidisperse(ratio, x) for x in xs]
    i = int(np.argmax(phis))
    return phis[i], xs[i]


@pytest.mark.parametrize("diameter", [1e-3, 1.0, 75.0, 1e5])
def test_monosized_is_the_fitted_constant_at_any_size(diameter):
    # Farr & Groot fit f so that equal spheres pack at 0.6435 (Scott & Kilgour: 0.637)
    assert rcp_fraction([diameter], [1.0]) == pytest.approx(0.6435, abs=0.002)


def test_chords_of_one_size_are_those_of_a_sphere():
    # chord lengths of a sphere hit at random have density 2L/D^2: mean 2D/3, median D/sqrt(2)
    L = rod_lengths([3.0], [1.0], rods=20000)
    assert L.max() <= 3.0 and np.all(np.diff(L) <= 0)
    assert L.mean() == pytest.approx(2.0, rel=1e-3)
    assert np.median(L) == pytest.approx(3.0 / np.sqrt(2.0), rel=1e-3)


@pytest.mark.parametrize("cut, expected", [((0.0, 1.0, 0.0), 0.733), ((0.1, 0.9, 0.0), 0.692)])
def test_lognormal_of_the_s_powder(cut, expected):
    d, n = number_grid(LogNormal(19.0, S_SIGMA), *cut)
    assert rcp_fraction(d, n) == pytest.approx(expected, abs=0.005)


def test_cutting_the_fines_below_5um():
    # the S powder as the case fits it (D50 18.9 um): cut below 5 um, 0.724 (packing-notes)
    case = load_case(PAPER_CASE)
    d, n = number_grid(case.powders["S"].psd, min_um=5.0)
    assert rcp_fraction(d, n) == pytest.approx(0.724, abs=0.005)


@pytest.mark.parametrize("ratio, expected", [(2, 0.682), (3, 0.730), (4, 0.767), (5, 0.788), (10, 0.827)])
def test_bidisperse_maxima(ratio, expected):
    phi, x = best_bidisperse(ratio)
    assert phi == pytest.approx(expected, abs=0.005)
    assert 0.18 <= x <= 0.30  # "at 19-29 vol % fines"


def test_bidisperse_limits():
    # a vanishing share of either size, or equal sizes, is the monosized packing
    for x in (1e-9, 1 - 1e-9):
        assert bidisperse(4, x) == pytest.approx(MONOSIZED_RCP, abs=0.002)
    assert bidisperse(1.0, 0.3) == pytest.approx(MONOSIZED_RCP, abs=0.002)
    # mixing never packs worse than one size
    assert all(bidisperse(3, x) > MONOSIZED_RCP for x in (0.05, 0.2, 0.5, 0.8))


def test_infinite_size_ratio_limit():
    # Furnas: fines of vanishing size fill the coarse packing's voids at their own packing,
    # phi -> 1 - (1 - phi_m)^2 = 0.873 at the fine volume fraction (1 - phi_m) phi_m / (1 - (1 - phi_m)^2).
    # The 1-D rule of packing-notes approaches it from below and levels off 0.013 short of it
    # (measured: 0.825, 0.849, 0.857, 0.859 at ratios 10, 30, 100, 300; stated in docs/models.md).
    pm = MONOSIZED_RCP
    furnas = 1 - (1 - pm) ** 2
    x = (1 - pm) * pm / furnas
    phis = [bidisperse(r, x, rods=50000) for r in (10, 30, 100, 300)]
    assert np.all(np.diff(phis) > 0)
    assert phis[-1] - phis[-2] < 0.3 * (phis[-2] - phis[-3]) + 1e-4  # levelling off
    assert phis[-1] < furnas
    assert phis[-1] == pytest.approx(furnas, abs=0.016)


def test_converges_in_the_number_of_rods():
    d, n = number_grid(LogNormal(19.0, S_SIGMA))
    phis = {N: rcp_fraction(d, n, N) for N in (1000, 5000, 20000, 100000)}
    assert abs(phis[1000] - phis[100000]) < 0.002
    assert abs(phis[5000] - phis[100000]) < 5e-4
    assert abs(phis[20000] - phis[100000]) < 1e-4


def test_wider_distributions_pack_denser():
    phis = [rcp_fraction(*number_grid(LogNormal(20.0, s))) for s in (0.05, 0.2, 0.4, 0.634, 0.9)]
    assert np.all(np.diff(phis) > 0)
    assert phis[0] == pytest.approx(MONOSIZED_RCP, abs=0.003)


def test_a_mixture_grid_holds_the_powders_by_volume():
    d, n = mixture_grid([Monodisperse(10.0), Monodisperse(40.0)], [0.25, 0.75])
    vol = n * d**3
    assert vol[d < 20].sum() / vol.sum() == pytest.approx(0.25, rel=1e-9)
    # and packs like the same bidisperse mix written by hand
    assert rcp_fraction(d, n) == pytest.approx(bidisperse(4.0, 0.25), abs=1e-3)


def test_rcp_model_on_the_paper_case():
    case = load_case(PAPER_CASE)
    full = parse_model("rcp").predict(case).set_index("mixture").value
    cut = parse_model("rcp:cut=10/90").predict(case).set_index("mixture").value
    one = parse_model("rcp:classes=quick").predict(case).set_index("mixture").value
    two = parse_model("rcp:classes=default").predict(case).set_index("mixture").value
    # the S powder alone: its PSD as in packing-notes
    assert full["8:0"] == pytest.approx(0.733, abs=0.005)
    assert cut["8:0"] == pytest.approx(0.692, abs=0.005)
    # one size per powder (the quick DEM resolution): the pure powders are monosized
    assert one["8:0"] == pytest.approx(MONOSIZED_RCP, abs=0.002)
    assert one["0:8"] == pytest.approx(MONOSIZED_RCP, abs=0.002)
    # two classes of the cut PSD per powder (default) lie between one size and the cut PSD itself
    assert (one < two).all() and (two <= cut + 1e-9).all()
    # a cut PSD packs worse than the whole one; the mixtures pack denser than either powder
    assert (cut < full).all()
    assert full.drop(["8:0", "0:8"]).min() > max(full["8:0"], full["0:8"])
    # hard-sphere ceiling: every measured tapped PF of Table 2 lies below the RCP of its PSD
    m = case.measurements
    tap = m[m.observable == "tap_pf"].set_index("mixture").value
    assert (tap < full[tap.index]).all()


@pytest.mark.parametrize("spec, message", [
    ("rcp:classes=abc", "classes must be one of"),
    ("rcp:classes=0", "classes must be one of"),
    ("rcp:cut=90/10", "needs low < high"),
    ("rcp:cut=10", "two numbers low/high"),
    ("rcp:cut=10/190", "between 0 and 100"),
    ("rcp:classes=fine,cut=10/90", "apply to the PSD only"),
    ("rcp:rods=10", "between 500"),
    ("rcp:min_um=1000", "no particles above"),
])
def test_rcp_options_refused(spec, message):
    with pytest.raises(InputError, match=message):
        parse_model(spec).predict(load_case(PAPER_CASE))
