"""Particle size distributions: fits, basis conversion, moments (known closed forms)."""

import math

import numpy as np
import pytest
from scipy import integrate

from packcli.particles.psd import (LogNormal, Monodisperse, Tabulated, fit_lognormal, lognormal_polydispersity,
                                   lognormal_skewness, number_fractions_of_mixture, radius_moments)


def test_fit_recovers_exact_lognormal_d_values():
    true = LogNormal(30.0, 0.45, "volume")
    dv = {p: true.d_value(p) for p in (0.1, 0.5, 0.9)}
    fit = fit_lognormal(dv)
    assert fit.psd.median_um == pytest.approx(30.0, rel=1e-12)
    assert fit.psd.sigma == pytest.approx(0.45, rel=1e-12)
    assert fit.max_relative_error < 1e-12


def test_fit_of_paper_s_powder_reproduces_its_d_values(paper_case):
    # S: D10/D50/D90 = 8.61/18.92/43.74 um (paper, section 3) is close to log-normal
    fit = paper_case.powders["S"].fit
    for p, d in {0.1: 8.61, 0.5: 18.92, 0.9: 43.74}.items():
        assert fit.fitted[p] == pytest.approx(d, rel=0.02)
    assert fit.max_relative_error < 0.02


def test_fit_error_of_skewed_l_powder_is_reported(paper_case):
    # L: 42.58/74.69/179.67 um is not log-normal (rods up to 200 um): ln-spacing 0.56 below, 0.88 above
    fit = paper_case.powders["L"].fit
    worst = max(abs(fit.fitted[p] / d - 1) for p, d in {0.1: 42.58, 0.5: 74.69, 0.9: 179.67}.items())
    assert fit.max_relative_error == pytest.approx(worst)
    assert 0.05 < fit.max_relative_error < 0.15


def test_two_d_values_fit_exactly():
    fit = fit_lognormal({0.1: 5.0, 0.9: 20.0})
    assert fit.max_relative_error < 1e-12
    assert fit.psd.median_um == pytest.approx(10.0)  # geometric mean of symmetric quantiles


def test_hatch_choate_round_trip_and_shift():
    v = LogNormal(50.0, 0.5, "volume")
    n = v.to_basis("number")
    assert n.median_um == pytest.approx(50.0 * math.exp(-3 * 0.25))
    assert n.to_basis("volume").median_um == pytest.approx(50.0)


def test_lognormal_number_moments_match_numerical_integration():
    psd = LogNormal(20.0, 0.6, "volume")
    mn, s = psd.number_median_um(), psd.sigma

    def pdf(d):
        return np.exp(-((np.log(d / mn)) ** 2) / (2 * s * s)) / (d * s * math.sqrt(2 * math.pi))

    for k in (1, 2, 3):
        val, _ = integrate.quad(lambda d: d**k * pdf(d), 0, np.inf, limit=200)
        assert psd.number_moment(k) == pytest.approx(val, rel=1e-6)


def test_volume_weighting_from_number_moments():
    # the volume median of a number log-normal: D50 of the d^3-weighted distribution
    psd = LogNormal(8.0, 0.4, "number")
    assert psd.d_value(0.5, "volume") == pytest.approx(8.0 * math.exp(3 * 0.16))


def test_lognormal_delta_and_skewness_closed_forms():
    s = 0.5
    m = radius_moments([LogNormal(10.0, s)], [1.0])
    assert m.polydispersity == pytest.approx(math.sqrt(math.exp(s * s) - 1), rel=1e-10)
    assert m.skewness == pytest.approx((math.exp(s * s) + 2) * math.sqrt(math.exp(s * s) - 1), rel=1e-8)
    assert lognormal_polydispersity(s) == pytest.approx(m.polydispersity)
    assert lognormal_skewness(s) == pytest.approx(m.skewness)


def test_monodisperse_has_zero_polydispersity():
    m = radius_moments([Monodisperse(40.0)], [1.0])
    assert m.mean_radius_um == 20.0
    assert m.polydispersity == 0.0


@pytest.mark.parametrize("w_small", [0.1, 0.5, 0.9])
def test_binary_mixture_of_monodisperse_spheres(w_small):
    a, b = 10.0, 40.0  # diameters
    m = radius_moments([Monodisperse(a), Monodisperse(b)], [w_small, 1 - w_small])
    # number fraction of small spheres: particles per mass ~ 1/d^3
    p = (w_small / a**3) / (w_small / a**3 + (1 - w_small) / b**3)
    mean = (p * a + (1 - p) * b) / 2
    assert m.mean_radius_um == pytest.approx(mean)
    assert m.polydispersity == pytest.approx(math.sqrt(p * (1 - p)) * (b - a) / 2 / mean)
    # Bernoulli skewness with the large size as "success" (probability 1 - p)
    assert m.skewness == pytest.approx((2 * p - 1) / math.sqrt(p * (1 - p)))


def test_number_fractions_follow_mass_over_particle_mass():
    nf = number_fractions_of_mixture([Monodisperse(1.0), Monodisperse(2.0)], [0.5, 0.5])
    assert nf[0] / nf[1] == pytest.approx(8.0)


def test_tabulated_fine_bins_match_lognormal():
    psd = LogNormal(30.0, 0.4, "volume")
    edges = np.exp(np.linspace(math.log(30) - 6 * 0.4, math.log(30) + 6 * 0.4, 400))
    from scipy.stats import norm

    cdf = norm.cdf(np.log(edges / 30.0) / 0.4)
    tab = Tabulated(tuple(edges), tuple(np.diff(cdf)), "volume")
    for k in (1, 2, 3):
        assert tab.number_moment(k) == pytest.approx(psd.number_moment(k), rel=2e-3)
    assert tab.d_value(0.5, "volume") == pytest.approx(30.0, rel=1e-3)
    assert tab.d_value(0.5, "number") == pytest.approx(psd.d_value(0.5, "number"), rel=5e-3)


def test_tabulated_single_log_uniform_bin_moments_are_exact():
    # volume fraction uniform in ln d on [a, b]: number density ~ d^-3 per ln d
    a, b = 10.0, 20.0
    tab = Tabulated((a, b), (1.0,), "volume")
    num = (b**-2 - a**-2) / -2  # int d^(1-3) dln d
    den = (b**-3 - a**-3) / -3
    assert tab.number_moment(1) == pytest.approx(num / den)
    assert tab.number_moment(3) == pytest.approx(math.log(b / a) / den)


def test_mini_case_table_psd_loads():
    from conftest import DATA
    from packcli.case.loader import load_case

    case = load_case(DATA / "mini_case")
    c = case.powders["C"].psd
    assert isinstance(c, Tabulated)
    assert c.d_value(0.2) == pytest.approx(50.0)
    assert c.d_value(0.6) == pytest.approx(60.0)
