"""Rules of the loop that no real run can provoke on demand: the DEM sweeps are replaced by a
stand-in whose answers are known, to check what calibrate and diagnose do with them."""

import shutil

import numpy as np
import pytest

from packcli.case.loader import load_case
from packcli.loop import calibrate as cal_mod
from packcli.loop import diagnose as diag_mod

from conftest import DEM_CASE


class _Res:
    def __init__(self):
        self.runs, self.failed = [], []


@pytest.fixture
def case(tmp_path):
    d = tmp_path / "case"
    shutil.copytree(DEM_CASE, d)
    return load_case(d)


def test_calibration_value_without_a_number_cannot_win(case, monkeypatch):
    # the 0:1 angle rises with the cohesion towards the measured 27 deg, but from 2e5 J/m3 on the
    # funnel arches (no number): fewer chi^2 terms must not make that value the answer
    def fake_sweep(c, settings, name, plan, *, resolution, jobs, replicates):
        k = settings.effects.get("cohesion", {}).get("cohesion_energy_density", 0.0)
        pred = {}
        for exp, mixtures in plan.items():
            for m in mixtures:
                if exp == "repose" and k < 2e5:
                    pred[(m, "repose_deg")] = (10.0 + 17.0 * k / 2e5, 0.5)
                if exp == "tap":
                    pred[(m, "tap_pf")] = (0.60, 0.005)
        return pred, _Res()

    monkeypatch.setattr(cal_mod, "predict", fake_sweep)
    c = cal_mod.calibrate(case, "baseline", "cohesion", ["repose_deg"], bounds=(1e4, 5e5), max_evals=12)
    assert c.value < 2e5
    assert c.value > 1e5  # it still goes as far as the runs allow (the angle is best near 2e5)
    assert any("counts as infeasible" in m for m in c.messages)


def test_diagnose_weakens_a_probe_that_arches_the_funnel(case, monkeypatch):
    # cohesion at its probe (5e4) arches the funnel; at 0.3 x probe it flows: the repose point is
    # measured there and the response taken per unit of cohesion, instead of being dropped
    calls = []

    def fake_sweep(c, settings, name, plan, *, resolution, jobs, replicates):
        calls.append((name, {e: list(m) for e, m in plan.items()}))
        k = settings.effects.get("cohesion", {}).get("cohesion_energy_density", 0.0)
        pred = {}
        for exp, mixtures in plan.items():
            for m in mixtures:
                if exp == "tap":
                    pred[(m, "tap_pf")] = (0.60 - 1e-7 * k, 0.002)
                elif k < 3e4:
                    pred[(m, "repose_deg")] = (10.0 + 3e-4 * k, 0.5)
        return pred, _Res()

    monkeypatch.setattr(diag_mod, "predict", fake_sweep)
    d = diag_mod.diagnose(case, candidates=["cohesion"])
    assert [n for n, _ in calls] == ["baseline", "baseline+cohesion", "baseline+cohesion+weak1"]
    assert calls[2][1] == {"repose": ["0:1"]}  # only the point that gave no number is rerun
    assert set(d.points.observable) == {"tap_pf", "repose_deg"}
    assert d.ranking[0]["points_used"] == 4
    assert any("measured there at cohesion_energy_density = 1.5e+04 J/m3" in n for n in d.notes)



# ---------------------------------------------------------------- the ranking on plain arrays
def _response(name, at_points, *, now=0.0, probe=1.0, lo=0.0, hi=10.0):
    return diag_mod.Response(name, "k", "1", lo, hi, now, probe, np.asarray(at_points, float), {})


def test_rank_finds_the_effect_the_residual_is_made_of():
    R_a = np.array([1.0, 2.0, -1.0, 0.5, 0.0])
    R_b = np.array([0.0, 0.0, 0.0, 0.0, 3.0])  # orthogonal: moves only the last point
    residual = 2.0 * R_a  # the truth: effect a at twice its probe
    labels = [f"m{i} tap_pf" for i in range(5)]
    ranking, chi2, common, _ = diag_mod.rank(residual, np.full(5, 0.1), labels, [_response("a", R_a),
                                                                              _response("b", R_b)])
    assert [r["effect"] for r in ranking] == ["a", "b"]
    assert ranking[0]["explained"] == pytest.approx(1.0) and ranking[0]["implied"] == pytest.approx(2.0)
    assert ranking[1]["explained"] == pytest.approx(0.0, abs=1e-12) and ranking[1]["scale"] == 0.0
    assert chi2 == pytest.approx(np.mean((residual / 0.1) ** 2)) and common.all()
    assert ranking[0]["evidence"][0] == "m1 tap_pf"  # the largest weighted contribution


def test_rank_caps_an_effect_at_its_physical_range_and_never_reverses_it():
    R = np.array([1.0, 1.0, 1.0])
    # the residual asks for 5 x the probe, but the range ends at 2 x: it explains what 2 x does
    ranking, *_ = diag_mod.rank(5.0 * R, np.ones(3), ["p0", "p1", "p2"], [_response("a", R, hi=2.0)])
    assert ranking[0]["implied"] == pytest.approx(5.0) and not ranking[0]["in_range"]
    assert ranking[0]["explained"] == pytest.approx(1 - (3.0 / 5.0) ** 2)
    # a residual of the opposite sign is not explained by a negative amount of the effect
    ranking, *_ = diag_mod.rank(-R, np.ones(3), ["p0", "p1", "p2"], [_response("a", R)])
    assert ranking[0]["scale"] == 0.0 and ranking[0]["explained"] == pytest.approx(0.0)


def test_rank_judges_every_candidate_on_the_same_points():
    R_a = np.array([1.0, 1.0, np.nan])  # a gave no number at the third point
    R_b = np.array([0.0, 0.0, 5.0])     # b explains the third point perfectly, but not on the common two
    ranking, _, common, _ = diag_mod.rank(np.array([1.0, 1.0, 5.0]), np.ones(3), ["p0", "p1", "p2"],
                                          [_response("a", R_a), _response("b", R_b)])
    assert common.tolist() == [True, True, False]
    assert [r["effect"] for r in ranking] == ["a", "b"] and ranking[0]["points_used"] == 2


def test_the_model_file_writer_writes_what_load_model_reads(case):
    from packcli.dem.models import load_model, model_text, write_model

    path = write_model(case, "written", description='cohesive "fines"', effects={"cohesion": {
        "cohesion_energy_density": 2.5e4}}, contact={"friction": 0.4}, comments=["made by a test"])
    text = path.read_text()
    assert text.startswith("# made by a test\n") and model_text('cohesive "fines"', {"cohesion": {
        "cohesion_energy_density": 2.5e4}}, {"friction": 0.4}, ["made by a test"]) == text
    m = load_model(case, "written")
    assert m.description == 'cohesive "fines"' and m.contact == {"friction": 0.4}
    assert m.effects == {"cohesion": {"cohesion_energy_density": 2.5e4}} and m.settings.contact.friction == 0.4


def test_a_written_model_file_holds_its_values_to_the_last_bit(case):
    """calibrate validates the model file it wrote and a later sweep renders it: both must be the
    decks of the optimiser's value, so the file keeps every bit of it (not 6 digits)."""
    from packcli.dem.models import load_model, write_model

    value = 10 ** -3.117301234567  # an optimiser's value in log space
    write_model(case, "bits", description="x", effects={"adhesion_eepa": {"surface_energy": value}},
                contact={"friction": 1 / 3})
    m = load_model(case, "bits")
    assert m.effects["adhesion_eepa"]["surface_energy"] == value and m.contact["friction"] == 1 / 3
