"""The EEPA adhesion effect (LIGGGHTS ``model edinburgh``): its closed forms, its deck, and real runs."""

import re
import sys
from pathlib import Path

import pytest

from packcli.case.loader import load_case
from packcli.dem.render import render
from packcli.dem.setup import build_setup
from packcli.effects import EFFECTS
from packcli.effects.adhesion_eepa import (VISCOUS_RESTITUTION, damping_over_hertz_at_rest, deck_surface_energy,
                                           deck_values, eepa_damping, hertz_damping, plastic_restitution,
                                           plasticity_ratio_for)

from conftest import DEM_CASE

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from eepa_rebound import DENSITY, MODULUS, POISSON, rebound, resting_decay  # noqa: E402  (one sphere on a wall in LIGGGHTS)


def test_plastic_restitution_limits_and_trend():
    assert plastic_restitution(0.0) == 1.0  # elastic: everything comes back
    assert plastic_restitution(1e-9) == pytest.approx(1.0, abs=1e-4)
    values = [plastic_restitution(x / 10) for x in range(10)]
    assert all(a > b for a, b in zip(values, values[1:]))  # more plastic, less rebound
    assert plastic_restitution(0.999) < 0.05
    with pytest.raises(ValueError):
        plastic_restitution(1.0)


def test_plasticity_ratio_inverts_the_restitution():
    for e in (0.3, 0.5, 0.8):
        lam = plasticity_ratio_for(e, viscous_restitution=0.95)
        assert plastic_restitution(lam) * 0.95 == pytest.approx(e, rel=1e-9)
    assert plasticity_ratio_for(0.99, viscous_restitution=0.95) == 0.0


def test_surface_energy_keeps_the_bond_number():
    # pull-off 1.5 pi gamma R against weight ~ R^3: gamma R / R^3 unchanged when R is scaled by s
    g, s = 2e-3, 10.0
    assert deck_surface_energy(g, s) * (s * 1.0) / (s * 1.0) ** 3 == pytest.approx(g * 1.0 / 1.0**3)


@pytest.fixture(scope="module")
def eepa_case():
    return load_case(DEM_CASE)


def _settings(case, **effects):
    s = case.dem
    for name, values in effects.items():
        s = EFFECTS[name].apply(s, EFFECTS[name].validate(values))
    return s


def test_deck_switches_the_normal_model_and_only_with_the_effect(eepa_case):
    plain = render(build_setup(eepa_case, "0:1", "fill", resolution="quick"), "3.8.0").files["in.deck"].decode()
    s = _settings(eepa_case, adhesion_eepa={"surface_energy": 2e-3}, rolling_resistance={"coefficient": 0.2})
    setup = build_setup(eepa_case, "0:1", "fill", resolution="quick", settings=s)
    deck = render(setup, "3.8.0").files["in.deck"].decode()
    assert "edinburgh" not in plain and "surfaceEnergy" not in plain
    assert "pair_style gran model edinburgh tangential history rolling_friction epsd2" in deck
    assert "wall/gran model edinburgh tangential history rolling_friction epsd2" in deck
    vals = deck_values(s.contact.restitution, 2e-3, s.size_scale)
    gam = re.search(r"surfaceEnergy peratomtypepair (\d+) (.*)", deck)
    n = int(gam.group(1))
    assert [float(x) for x in gam.group(2).split()] == pytest.approx([2e-3 * s.size_scale**2] * n * n)
    k2 = re.search(r"UnloadingStiffness peratomtypepair \d+ (\S+)", deck)
    assert float(k2.group(1)) == pytest.approx(vals["unloading_stiffness"], rel=1e-8)
    # the case's restitution is carried by the plasticity and the deck's viscous coefficient together
    rest = re.search(r"coefficientRestitution peratomtypepair \d+ (\S+)", deck)
    assert float(rest.group(1)) == vals["viscous_restitution"]
    assert plastic_restitution(vals["plasticity_ratio"]) * vals["viscous_restitution"] == pytest.approx(
        eepa_case.dem.contact.restitution)
    alone = build_setup(eepa_case, "0:1", "fill", resolution="quick",
                        settings=_settings(eepa_case, adhesion_eepa={"surface_energy": 2e-3},
                                           rolling_resistance={"coefficient": 0.0},
                                           wall_rolling_resistance={"coefficient": 0.0}))
    assert alone.contact_line == "model edinburgh tangential history"


def test_model_file_with_eepa(tmp_path, eepa_case):
    import shutil

    from packcli.dem.models import load_model

    d = tmp_path / "case"
    shutil.copytree(DEM_CASE, d)
    (d / "models").mkdir()
    (d / "models" / "eepa.toml").write_text("[effects.adhesion_eepa]\nsurface_energy = 5e-3\n")
    m = load_model(load_case(d), "eepa")
    assert m.settings.effects["adhesion_eepa"] == {"surface_energy": 5e-3}
    assert EFFECTS["adhesion_eepa"].parameter("surface_energy").unit == "J/m2"


@pytest.mark.liggghts
@pytest.mark.parametrize("plasticity", [0.3, 0.7])
@pytest.mark.parametrize("v0", [0.2, 1.0])
def test_liggghts_edinburgh_rebound_is_the_plastic_restitution(tmp_path, liggghts, plasticity, v0):
    # a 1 mm sphere hits a wall head-on with (almost) no viscous damping: the rebound speed over
    # the impact speed must be plastic_restitution(lambda), whatever the speed
    assert rebound(tmp_path, plasticity=plasticity, v0=v0) == pytest.approx(plastic_restitution(plasticity), rel=0.005)


@pytest.mark.liggghts
@pytest.mark.parametrize("diameter", [1.9e-4, 1.5e-3])  # the paper case's S and coarse L deck spheres
@pytest.mark.parametrize("v0", [0.04, 1.0])  # a tap's drop (a stroke of ~0.1 mm) to a pour's fall
def test_liggghts_edinburgh_impacts_rebound_near_the_cases_restitution(tmp_path, liggghts, diameter, v0):
    # LIGGGHTS sizes EEPA's damping with k1 in N/m^1.5 as if it were N/m: the coefficientRestitution
    # the deck writes is not the viscous rebound (0.95 written rebounded with 0.24-0.60 here, 0.17-0.36
    # with the plasticity). The deck's value leaves the plasticity most of the case's restitution
    alone = rebound(tmp_path, plasticity=0.0, v0=v0, written=VISCOUS_RESTITUTION, diameter=diameter)
    assert 0.7 <= alone < 1.0
    e_case = 0.5  # the paper case's (ASSUMED) restitution
    both = rebound(tmp_path, plasticity=plasticity_ratio_for(e_case), v0=v0, written=VISCOUS_RESTITUTION,
                   diameter=diameter)
    assert 0.78 * e_case <= both <= e_case


def test_eepa_damps_a_resting_contact_as_the_hertz_baseline():
    # the reason for the written value: at the overlap one weight presses, EEPA's one damping constant
    # is the Hertz baseline's within a factor of two for the paper case's deck D50s (S 190 um, L 750 um);
    # 0.95 damped it 2.7-4.7 times harder (beds compacted less under the taps), 0.999 ten times less
    case = load_case(ROOT / "cases" / "fe-amorphous-bimodal")
    c, rho = case.dem.contact, case.true_density * 1000.0  # g/cm3 -> kg/m3
    for d50 in (190e-6, 750e-6):
        ratio = damping_over_hertz_at_rest(VISCOUS_RESTITUTION, c.restitution, d50 / 2, rho, c.youngs_modulus_pa,
                                           c.poisson_ratio)
        assert 0.5 <= ratio <= 1.0
        assert damping_over_hertz_at_rest(0.95, c.restitution, d50 / 2, rho, c.youngs_modulus_pa,
                                          c.poisson_ratio) > 2.5
    # the damping constant grows with the written value's |ln e|, the Hertz one with the overlap
    assert damping_over_hertz_at_rest(0.999, 0.5, 95e-6, 6280.0, 5e6, 0.3) < 0.1



@pytest.mark.liggghts
@pytest.mark.parametrize("diameter", [1.9e-4, 1.5e-3])  # the paper case's S and coarse L deck spheres
def test_liggghts_damps_a_resting_contact_as_the_formulas_say(tmp_path, liggghts, diameter):
    # one sphere resting on a wall, nudged: its oscillation decays at gamma / 2m, which checks both
    # damping formulas damping_over_hertz_at_rest is made of against LIGGGHTS itself, and the
    # resting overlap against k1 d^1.5 = the weight
    hertz = resting_decay(tmp_path, written=0.5, diameter=diameter, model="hertz")
    m, k1, overlap = hertz["m_eff"], hertz["k1"], hertz["expected_overlap"]
    assert hertz["overlap"] == pytest.approx(overlap, rel=1e-3)
    assert hertz["decay_rate"] == pytest.approx(hertz_damping(0.5, m, k1, overlap) / (2 * m), rel=0.01)
    for written in (VISCOUS_RESTITUTION, 0.999):
        eepa = resting_decay(tmp_path, written=written, diameter=diameter)
        assert eepa["overlap"] == pytest.approx(overlap, rel=1e-3)
        assert eepa["decay_rate"] == pytest.approx(eepa_damping(written, m, k1) / (2 * m), rel=0.01)
        assert eepa["decay_rate"] / hertz["decay_rate"] == pytest.approx(
            damping_over_hertz_at_rest(written, 0.5, diameter / 2, DENSITY, MODULUS, POISSON, on_wall=True), rel=0.01)

@pytest.mark.liggghts
def test_adhesive_powder_packs_looser_and_arches_the_funnel(dem_runs):
    (_, none), (_, sticky), (_, flows), (_, arch) = dem_runs.many([
        ("fill", "0:1", dict(effects={"adhesion_eepa": {"surface_energy": 1e-9}})),
        ("fill", "0:1", dict(effects={"adhesion_eepa": {"surface_energy": 2e-2}}, max_settle_time_s=1.0)),
        ("repose", "1:0", dict(effects={"adhesion_eepa": {"surface_energy": 1e-9}})),
        ("repose", "1:0", dict(effects={"adhesion_eepa": {"surface_energy": 1e-2}}))])
    assert none.ok and sticky.ok, (none.message, sticky.message)
    # measured: 0.47 -> 0.43 on this 136-sphere bed (replicate sd 0.01)
    assert sticky.result["bulk_pf"] < none.result["bulk_pf"] - 0.02
    # without adhesion the funnel discharges and leaves a heap; with it the powder arches over the
    # orifice (measured here: flows up to 3e-3 J/m2, arches from 5e-3) - never a number
    assert flows.ok and flows.result["passed_fraction"] > 0.9, (flows.failure, flows.message)
    assert not arch.ok and arch.failure == "no_flow" and "repose_deg" not in (arch.result or {})
