"""The funnel's plate as a surface of its own: the base of the fixed-funnel method, rough so that
it holds the heap, apart from the container and funnel walls; effects that change the walls or
the particles leave it alone unless they name it."""

import dataclasses
import re

import pytest
from conftest import DEM_CASE, PAPER_CASE

from packcli.case.loader import load_case
from packcli.dem.render import render
from packcli.dem.setup import build_setup
from packcli.effects import EFFECTS


def matrix(deck: str, prop: str):
    """The per-pair matrix of a property in a deck, as rows."""
    m = re.search(rf"{prop} peratomtypepair (\d+) ([^\n]+)", deck)
    n = int(m.group(1))
    vals = [float(x) for x in m.group(2).split()]
    assert len(vals) == n * n
    return [vals[i * n:(i + 1) * n] for i in range(n)]


def deck(case, mixture, experiment, settings=None):
    setup = build_setup(case, mixture, experiment, resolution="quick", settings=settings)
    return setup, render(setup, "3.8.0").files["in.deck"].decode()


def rough(case):
    """The case with a rough plate of its own (the paper case's values)."""
    return dataclasses.replace(case.dem, repose={**case.dem.repose, "plate_friction": 0.9,
                                                 "plate_rolling_friction": 0.9})


def test_the_plate_is_its_own_type_with_its_own_friction():
    case = load_case(DEM_CASE)
    setup, text = deck(case, "1:1", "repose", settings=rough(case))
    assert setup.plate_type == setup.wall_type + 1 == setup.n_types == 4
    assert f"plate.stl type {setup.plate_type}" in text and f"funnel.stl type {setup.wall_type}" in text
    mu = matrix(text, "coefficientFriction")
    roll = matrix(text, "coefficientRollingFriction")
    p, w = setup.plate_type - 1, setup.wall_type - 1
    assert mu[0][p] == mu[p][1] == 0.9 and roll[0][p] == 0.9  # the rough base (ASSUMED defaults)
    assert mu[0][w] == mu[0][1] == 0.5 and roll[0][w] == roll[0][1] == 0.1  # the case's walls
    # restitution and the rest of the plate: as the walls
    e = matrix(text, "coefficientRestitution")
    assert e[0][p] == e[0][w]


def test_beds_have_no_plate_and_an_unset_plate_is_part_of_the_walls():
    case = load_case(DEM_CASE)
    for experiment in ("fill", "tap"):
        setup, text = deck(case, "1:1", experiment, settings=rough(case))
        assert setup.plate_type == 0 and setup.n_types == setup.wall_type == 3
    setup, text = deck(case, "1:1", "repose")  # the test case sets no plate values
    assert setup.plate_type == 0 and f"plate.stl type {setup.wall_type}" in text
    assert "surface of its own" not in text


@pytest.mark.parametrize("effect, values, prop, side", [
    ("wall_friction", {"coefficient": 0.2}, "coefficientFriction", "wall"),
    ("wall_rolling_resistance", {"coefficient": 0.3}, "coefficientRollingFriction", "wall"),
    ("rolling_resistance", {"coefficient": 0.6}, "coefficientRollingFriction", "particle"),
    ("wall_adhesion", {"cohesion_energy_density": 5e4}, "cohesionEnergyDensity", "wall")])
def test_effects_on_walls_or_particles_leave_the_plate_alone(effect, values, prop, side):
    case = load_case(DEM_CASE)
    s = EFFECTS[effect].apply(rough(case), values)
    setup, text = deck(case, "0:1", "repose", settings=s)
    p, w = setup.plate_type - 1, setup.wall_type - 1
    assert matrix(text, "coefficientFriction")[0][p] == 0.9
    assert matrix(text, "coefficientRollingFriction")[0][p] == 0.9
    value = next(iter(values.values()))
    m = matrix(text, prop)
    if side == "wall":  # the container and the funnel, not the particles
        assert m[0][w] == value and m[0][0] != value
    else:  # the particles, not the walls (the case's wall rolling friction 0.1)
        assert m[0][0] == value and m[0][w] == 0.1
    if prop == "cohesionEnergyDensity":  # a property an effect brings does not reach the plate
        assert m[0][p] == 0.0


def test_a_case_sets_its_plate(tmp_path):
    case = load_case(PAPER_CASE)
    setup, deck_text = deck(case, "8:0", "repose")
    p = setup.plate_type - 1
    assert setup.plate_type and matrix(deck_text, "coefficientFriction")[0][p] == 0.9
    assert "surface of its own (type 3: friction 0.9, rolling friction 0.9)" in deck_text
    s = dataclasses.replace(case.dem, repose={**case.dem.repose, "plate_friction": 0.7, "plate_rolling_friction": 0.4})
    setup, deck_text = deck(case, "0:8", "repose", settings=s)
    p = setup.plate_type - 1
    assert matrix(deck_text, "coefficientFriction")[0][p] == 0.7
    assert matrix(deck_text, "coefficientRollingFriction")[0][p] == 0.4


def run_heap(tmp_path, case, mixture, settings):
    from packcli.dem.experiments import read_results
    from packcli.dem.profile import Profile
    from packcli.dem.runner import execute

    setup = build_setup(case, mixture, "repose", resolution="quick", settings=settings)
    r = render(setup, Profile.from_env().version())
    return execute(r, tmp_path, timeout_s=900, read_results=read_results)


@pytest.mark.liggghts
def test_a_rough_plate_holds_the_heap_a_smooth_one_less(tmp_path, liggghts):
    """Real runs, the test case's 0.75 mm spheres (rolling friction 0.1): on a rough base (0.9 /
    0.9) the heap stands; on a plate with the walls' values (friction 0.5, rolling 0.1) it stands
    lower or runs off (no heap)."""
    case = load_case(DEM_CASE)
    assert "plate_friction" not in case.dem.repose  # the plate is part of the walls
    held = run_heap(tmp_path, case, "0:1", rough(case))
    smooth = run_heap(tmp_path, case, "0:1", case.dem)
    assert held.ok, (held.failure, held.message)
    assert 5.0 < held.result["repose_deg"] < 60.0
    assert smooth.failure == "no_heap" or (smooth.ok and smooth.result["repose_deg"] < held.result["repose_deg"]), \
        (smooth.failure, smooth.result)
