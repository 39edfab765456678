"""LPM, CPM and the wall correction against limits and published values."""


import numpy as np
import pytest

from packcli.models.cpm import COMPACTION_INDEX, cpm_packing_fraction, virtual_packing
from packcli.models.lpm import interaction, lpm_packing_fraction
from packcli.models.registry import parse_model
from packcli.models.wall import wall_packing_correction
from packcli.errors import InputError

XS = np.linspace(0.0, 1.0, 201)  # fine volume fraction


def _optimum(pf_of_fine_fraction):
    pf = np.array([pf_of_fine_fraction(x) for x in XS])
    return XS[pf.argmax()], pf.max()


# ---------------------------------------------------------------- LPM
def test_lpm_interaction_functions_limits():
    for abc in ((3.33, 2.81, 2.77), (1.97, 0.36, 3.67)):
        assert interaction(0.0, *abc) == 1.0 and interaction(1.0, *abc) == 0.0


@pytest.mark.parametrize("xs", [0.0, 0.3, 0.7, 1.0])
def test_lpm_equal_sizes_mix_linearly_in_specific_volume(xs):
    # r = 1: V = X1 V1 + X2 V2 (the same particles, only labelled differently)
    phi = lpm_packing_fraction([10, 10], [xs, 1 - xs], [0.6, 0.64])
    assert 1 / phi == pytest.approx(xs / 0.6 + (1 - xs) / 0.64)


@pytest.mark.parametrize("xs", [0.1, 0.26, 0.5, 0.9])
def test_lpm_tiny_fines_reduce_to_furnas(xs):
    p = 0.64
    phi = lpm_packing_fraction([1e-9, 1.0], [xs, 1 - xs], [p, p])
    furnas = 1 / max((1 - xs) / p, xs / p + (1 - xs))
    assert phi == pytest.approx(furnas, rel=1e-6)


def test_lpm_furnas_optimum():
    # Furnas (1931): with r -> 0 the densest binary packing is phi (2 - phi) at X_L = 1/(2 - phi)
    p = 0.64
    x, pf = _optimum(lambda xs: lpm_packing_fraction([1e-9, 1.0], [xs, 1 - xs], [p, p]))
    assert pf == pytest.approx(p * (2 - p), rel=2e-3)
    assert 1 - x == pytest.approx(1 / (2 - p), abs=0.005)


# Binary spheres at size ratio ~0.25 are densest with about 20-45 % fines by volume: Furnas's
# r -> 0 limit 1 - 1/(2 - phi) = 26.5 % for phi = 0.64, McGeary (J. Am. Ceram. Soc. 44, 513
# (1961)) ~30 % for binary mixtures of large size ratio, the paper's ref. [22] 40 %.
OPTIMUM_FINES_BAND = (0.20, 0.45)


def test_lpm_optimum_fine_fraction_at_size_ratio_quarter():
    x, pf = _optimum(lambda xs: lpm_packing_fraction([0.25, 1.0], [xs, 1 - xs], [0.64, 0.64]))
    assert OPTIMUM_FINES_BAND[0] <= x <= OPTIMUM_FINES_BAND[1]
    assert 0.64 < pf < 0.64 * (2 - 0.64)


def test_lpm_denser_for_smaller_size_ratio():
    pf = [lpm_packing_fraction([r, 1.0], [0.3, 0.7], [0.62, 0.62]) for r in (0.8, 0.5, 0.25, 0.1)]
    assert all(b > a for a, b in zip(pf, pf[1:]))


# ---------------------------------------------------------------- CPM
@pytest.mark.parametrize("K", [4.1, 4.75, 9.0])
def test_cpm_monosized(K):
    # one class: Phi = beta K / (1 + K)
    assert cpm_packing_fraction([10.0], [1.0], [0.74], K) == pytest.approx(0.74 * K / (1 + K))


def test_cpm_equal_sizes_are_one_class():
    one = cpm_packing_fraction([10.0], [1.0], [0.7], 4.75)
    two = cpm_packing_fraction([10.0, 10.0], [0.4, 0.6], [0.7, 0.7], 4.75)
    assert two == pytest.approx(one, rel=1e-9)


def test_cpm_virtual_packing_tiny_fines_is_furnas():
    b = 0.64
    for ys in (0.1, 0.3, 0.6):
        g = virtual_packing([1.0, 1e-14], [1 - ys, ys], [b, b])
        # coarse dominant: beta / (1 - y_fine); fine dominant: beta / (1 - (1 - beta) y_coarse)
        assert g[0] == pytest.approx(b / (1 - ys), rel=1e-6)
        assert g[1] == pytest.approx(b / (1 - (1 - b) * (1 - ys)), rel=1e-6)


def test_cpm_approaches_virtual_packing_as_k_grows():
    d, y, beta = [1.0, 0.3], [0.7, 0.3], [0.64, 0.64]
    gmin = virtual_packing(d, y, beta).min()
    vals = [cpm_packing_fraction(d, y, beta, K) for K in (4.1, 9.0, 100.0, 1e5)]
    assert all(b > a for a, b in zip(vals, vals[1:]))
    assert vals[-1] == pytest.approx(gmin, rel=1e-3)


def test_cpm_optimum_fine_fraction_at_size_ratio_quarter():
    beta = 0.64 * (1 + 4.75) / 4.75  # a monosized tapped PF of 0.64
    x, pf = _optimum(lambda ys: cpm_packing_fraction([1.0, 0.25], [1 - ys, ys], [beta, beta], 4.75))
    assert OPTIMUM_FINES_BAND[0] <= x <= OPTIMUM_FINES_BAND[1]
    assert pf > 0.64


def test_cpm_optimum_moves_to_more_fines_as_sizes_approach():
    beta = 0.64 * (1 + 4.75) / 4.75
    xs = [_optimum(lambda ys: cpm_packing_fraction([1.0, r], [1 - ys, ys], [beta, beta], 4.75))[0]
          for r in (0.05, 0.25, 0.5)]
    assert xs[0] < xs[1] < xs[2]


def test_compaction_indices_are_de_larrards():
    assert COMPACTION_INDEX == {"poured": 4.1, "rodded": 4.5, "vibrated": 4.75, "vibrated_pressed": 9.0}


# ---------------------------------------------------------------- wall effect
def test_wall_correction_is_benyahia_oneill():
    # eps = 0.1504 + 0.2024/psi + 1.0814/(D/d + 0.1226)^2 with psi = 1
    for q in (2.0, 5.0, 10.0, 40.0):
        eps = 0.1504 + 0.2024 + 1.0814 / (q + 0.1226) ** 2
        eps_inf = 0.1504 + 0.2024
        assert (1 - eps) - (1 - eps_inf) == pytest.approx(wall_packing_correction(q))
    assert abs(wall_packing_correction(1000.0)) < 2e-6


def test_wall_corrected_model_on_case(paper_case):
    base = parse_model("table:desmond").predict(paper_case)
    narrow = parse_model("table:desmond,wall_mm=0.2").predict(paper_case)
    wide = parse_model("table:desmond,wall_mm=20").predict(paper_case)
    assert (narrow.value < base.value).all()  # a narrow cylinder packs looser
    assert np.allclose(wide.value, base.value, atol=1e-4)  # a 20 mm cylinder does not matter here
    assert (wide.D_over_d > 50).all() and wide.note.str.contains("D/d").all()


# ---------------------------------------------------------------- on the paper case
def test_lpm_cpm_reproduce_the_pure_powders_they_are_anchored_to(paper_case):
    for spec in ("lpm", "cpm", "lpm:classes=4", "cpm:classes=4"):
        pred = parse_model(spec).predict(paper_case).set_index("mixture")
        assert pred.loc["8:0", "value"] == pytest.approx(0.7202, abs=1e-6), spec
        assert pred.loc["0:8", "value"] == pytest.approx(0.6099, abs=1e-6), spec
        assert pred.loc["8:0", "anchored"] and not pred.loc["5:3", "anchored"]
        # and a bimodal mix packs denser than either pure powder
        assert pred.loc["5:3", "value"] > 0.7202


def test_pure_spheres_option(paper_case):
    pred = parse_model("lpm:pure=spheres").predict(paper_case).set_index("mixture")
    assert pred.loc["0:8", "value"] == pytest.approx(0.64)
    assert not pred.anchored.any()


@pytest.mark.parametrize("spec, msg", [
    ("lpm:classes=0", "classes must be between 1 and 12"),
    ("lpm:classes=two", "classes must be an integer"),
    ("cpm:K=-1", "K must be between"),
    ("lpm:f=1/2", "f must be three numbers"),
    ("cpm:wall_mm=abc", "wall_mm must be a number"),
    ("lpm:pure=guess", "pure must be one of"),
])
def test_bad_model_options(spec, msg):
    with pytest.raises(InputError, match=msg):
        parse_model(spec)
