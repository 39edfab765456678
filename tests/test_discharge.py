"""The funnel's discharge time (analysis/discharge.py) on records whose answer is known."""

import numpy as np
import pytest

from packcli.analysis.checks import Unphysical
from packcli.analysis.discharge import flow_coefficient, funnel_discharge
from packcli.errors import ReadError

N, M, DT = 1000, 2e-7, 1e-5  # particles, kg each, s per step


def emptying(steps, total_steps):
    """A funnel that empties at a constant rate over ``total_steps``."""
    return np.clip(np.round(N * (1 - np.asarray(steps) / total_steps)), 0, N)


def test_a_steady_discharge_takes_the_middle_sixty_percent_of_its_time():
    steps = np.arange(100, 20001, 100)
    d = funnel_discharge(steps, emptying(steps, 10000), total=N, dt=DT, particle_mass=M, where="x")
    # 20 % through at step 2000, 80 % at 8000: 6000 steps of 1e-5 s; 600 particles in that time
    assert d["discharge_s"] == pytest.approx(0.06, rel=1e-6)
    assert d["discharge_kg_s"] == pytest.approx(600 * M / 0.06, rel=1e-6)


def test_a_slower_flow_takes_longer_in_proportion():
    steps = np.arange(100, 40001, 100)
    fast, slow = (funnel_discharge(steps, emptying(steps, T), total=N, dt=DT, particle_mass=M, where="x")
                  for T in (10000, 25000))
    assert slow["discharge_s"] / fast["discharge_s"] == pytest.approx(2.5, rel=1e-3)


def test_a_funnel_that_never_lets_most_of_the_charge_through_has_no_discharge_time():
    steps = np.arange(100, 20001, 100)
    held = np.maximum(emptying(steps, 10000), 0.3 * N)  # an arch holds 30 %
    assert funnel_discharge(steps, held, total=N, dt=DT, particle_mass=M, where="x") == {}


def test_a_particle_bouncing_back_above_the_orifice_does_not_move_the_times():
    steps = np.arange(100, 20001, 100)
    counts = emptying(steps, 10000)
    bounced = counts.copy()
    bounced[steps > 9000] += 3  # after 80 % passed, three rebound above the tip
    a, b = (funnel_discharge(steps, c, total=N, dt=DT, particle_mass=M, where="x") for c in (counts, bounced))
    assert a == b


@pytest.mark.parametrize("steps, counts, message", [
    ([100, 100, 300], [900, 500, 0], "steps do not increase"),
    ([100, 200, 300], [1200, 500, 0], "1200 particles above the orifice of 1000"),
])
def test_a_record_that_cannot_be_is_unphysical(steps, counts, message):
    with pytest.raises(Unphysical, match=message):
        funnel_discharge(steps, counts, total=N, dt=DT, particle_mass=M, where="run/stdout.txt")


def test_a_garbled_funnel_line_names_the_file(tmp_path):
    from packcli.dem.experiments.repose import read_discharge

    (tmp_path / "stdout.txt").write_text("PACKCLI funnel 100 900\nPACKCLI funnel 200 x\n")
    with pytest.raises(ReadError, match=r"stdout.txt: a 'PACKCLI funnel' line"):
        read_discharge(tmp_path, {"dt": DT, "mean_particle_mass": M}, N)


def test_a_flow_at_beverloos_rate_has_his_coefficient_times_the_bulk_packing():
    # W = C rho_b sqrt(g) (D - 1.4 d)^2.5 with C = 0.58 and rho_b = 0.6 rho_s (Beverloo et al. 1961)
    rho, D, d = 7000.0, 2.5e-3, 50e-6
    w = 0.58 * 0.6 * rho * 9.81**0.5 * (D - 1.4 * d) ** 2.5
    assert flow_coefficient(w, solid_density=rho, orifice_m=D, diameter_m=d) == pytest.approx(0.348, rel=1e-3)
    assert np.isnan(flow_coefficient(w, solid_density=rho, orifice_m=D, diameter_m=D))  # a particle wide
