"""Effects as plug-ins and DEM model files (the groundwork of the validation loop)."""

import shutil

import pytest

from packcli.case.loader import load_case
from packcli.dem.models import load_model
from packcli.dem.render import render
from packcli.dem.setup import build_setup
from packcli.effects import EFFECTS
from packcli.errors import InputError

from conftest import DEM_CASE


def test_every_effect_declares_itself():
    for e in EFFECTS.values():
        assert e.description and e.moves and e.parameters
        for p in e.parameters:
            assert p.lo <= p.probe <= p.hi and p.unit and p.description


@pytest.fixture
def case_dir(tmp_path):
    d = tmp_path / "case"
    shutil.copytree(DEM_CASE, d)
    (d / "models").mkdir()
    return d


def test_baseline_without_a_file_is_the_case(case_dir):
    case = load_case(case_dir)
    m = load_model(case, "baseline")
    assert m.settings == case.dem and m.effects == {}


def test_model_file_switches_effects_on(case_dir):
    (case_dir / "models" / "sticky.toml").write_text(
        '[model]\ndescription = "cohesive fines"\n[effects.cohesion]\ncohesion_energy_density = 2e4\n'
        "[effects.psd_width]\nclasses_per_powder = 2\n[contact]\nfriction = 0.4\n")
    case = load_case(case_dir)
    m = load_model(case, "sticky")
    assert m.settings.contact.cohesion_energy_density == 2e4 and m.settings.contact.friction == 0.4
    s = build_setup(case, "1:1", "fill", resolution="quick", settings=m.settings)
    assert len(s.classes) == 2  # two monodisperse powders stay one class each
    deck = render(s, "3.8.0").files["in.deck"].decode()
    assert "cohesion sjkr" in deck and "cohesionEnergyDensity" in deck


@pytest.mark.parametrize("text, msg", [
    ("[effects.glue]\nstrength = 1\n", "effects.glue: unknown effect 'glue'"),
    ("[effects.cohesion]\ncohesion_energy_density = 1e9\n", "outside the physical range"),
    ("[effects.cohesion]\nenergy = 1\n", "effects.cohesion.energy: unknown parameter"),
    ("[effects.rolling_resistance]\n", "effects.rolling_resistance.coefficient: missing"),
    ('[effects.rolling_resistance]\ncoefficient = "high"\n', "must be a number"),
    ("[contact]\nrestitution = 2.0\n", "contact.restitution: must be <= 0.99"),
])
def test_bad_model_files(case_dir, text, msg):
    (case_dir / "models" / "bad.toml").write_text(text)
    case = load_case(case_dir)
    with pytest.raises(InputError, match=msg) as e:
        load_model(case, "bad")
    assert "bad.toml" in str(e.value)


def test_unknown_model_name(case_dir):
    with pytest.raises(InputError, match="no model file"):
        load_model(load_case(case_dir), "nosuch")


def test_triage_bond_number_from_the_stated_hamaker_constant(case_dir):

    import pandas as pd

    from packcli.loop.diagnose import triage

    text = (case_dir / "case.toml").read_text().replace("true_density_g_cm3 = 6.28",
                                                        "true_density_g_cm3 = 6.28\nhamaker_constant_j = 1e-19")
    (case_dir / "case.toml").write_text(text)
    case = load_case(case_dir)
    assert case.hamaker_constant == 1e-19
    pts = pd.DataFrame({"mixture": ["1:0", "1:1", "0:1"], "observable": ["tap_pf"] * 3,
                        "residual": [0.03, 0.02, 0.01], "sigma": [0.01] * 3})
    rows = triage(case, pts)
    bond = [r for r in rows if r["group"] == "bond_number"]
    assert len(bond) == 1
    # finer powder, more cohesive relative to its weight: the residual grows with the fines fraction,
    # and so does the Bond number -> positive correlation
    assert bond[0]["correlation_with_z"] > 0.9
