"""Rules of the loop that no real run can provoke on demand: the DEM sweeps are replaced by a
stand-in whose answers are known, to check what calibrate and diagnose do with them."""

import math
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


def _rising_heap(k_for_measured, arches_from=math.inf):
    """A stand-in sweep whose 0:1 angle rises with the cohesion and meets the measured 27 deg at
    k_for_measured J/m3; from arches_from on the funnel arches (no angle)."""
    def fake_sweep(c, settings, name, plan, *, resolution, jobs, replicates, timeout_s):
        k = settings.effects.get("cohesion", {}).get("cohesion_energy_density", 0.0)
        pred = {}
        for exp, mixtures in plan.items():
            for m in mixtures:
                if exp == "repose" and k < arches_from:
                    pred[(m, "repose_deg")] = (10.0 + 17.0 * k / k_for_measured, 0.5)
                if exp == "tap":
                    pred[(m, "tap_pf")] = (0.60, 0.005)
        return pred, _Res()
    return fake_sweep


def test_calibration_value_without_a_number_cannot_win(case, monkeypatch):
    # the 0:1 angle rises with the cohesion towards the measured 27 deg, but from 2e5 J/m3 on the
    # funnel arches (no number): fewer chi^2 terms must not make that value the answer
    monkeypatch.setattr(cal_mod, "predict", _rising_heap(2e5, arches_from=2e5))
    c = cal_mod.calibrate(case, "baseline", "cohesion", ["repose_deg"], bounds=(1e4, 5e5), max_evals=12)
    assert c.fitted[0].value < 2e5
    assert c.fitted[0].value > 1e5  # it still goes as far as the runs allow (the angle is best near 2e5)
    assert any("counts as infeasible" in m for m in c.messages)


@pytest.mark.parametrize("k_for_measured, bounds, open_side", [
    (1e6, (1e4, 5e5), "upper"),  # the angle is still short of the measurement at the top of the bounds
    (5e3, (1e4, 5e5), "lower"),  # already past it at the bottom
])
def test_a_calibration_whose_optimum_lies_beyond_its_bounds_says_so(case, monkeypatch, k_for_measured, bounds,
                                                                    open_side):
    monkeypatch.setattr(cal_mod, "predict", _rising_heap(k_for_measured))
    c = cal_mod.calibrate(case, "baseline", "cohesion", ["repose_deg"], bounds=bounds, max_evals=6)
    edge = bounds[1] if open_side == "upper" else bounds[0]
    xs = [e[0][0] for e in c.evaluations]
    assert c.fitted[0].value == (max(xs) if open_side == "upper" else min(xs))
    assert math.isnan(c.fitted[0].sigma)  # one flank of chi^2 is no interval about a minimum
    note = [m for m in c.messages if "not bracketed" in m]
    assert len(note) == 1 and f"{open_side} bound {edge:g}" in note[0] and "widen --bounds" in note[0]
    assert "(uncertainty not known)" in cal_mod.format_calibration(c)


def test_a_bracketed_calibration_has_an_uncertainty_and_no_bound_note(case, monkeypatch):
    monkeypatch.setattr(cal_mod, "predict", _rising_heap(1e5))  # the angle meets 27 deg inside 1e4..5e5
    c = cal_mod.calibrate(case, "baseline", "cohesion", ["repose_deg"], bounds=(1e4, 5e5), max_evals=10)
    assert c.fitted[0].value == pytest.approx(1e5, rel=0.05)
    assert 0 < c.fitted[0].sigma < c.fitted[0].value
    assert not any("not bracketed" in m for m in c.messages)


@pytest.mark.parametrize("evals, side", [
    ([(1.0, 5.0), (2.0, 3.0), (3.0, 1.0)], "upper"),
    ([(1.0, 1.0), (2.0, 3.0)], "lower"),
    ([(1.0, 5.0), (2.0, 1.0), (3.0, 2.0)], None),
    ([(2.0, 1.0)], None),  # one evaluation says nothing about either side
])
def test_the_open_side_is_where_no_worse_evaluation_lies_beyond_the_best(evals, side):
    assert cal_mod.unbracketed_side(evals) == side


def test_diagnose_weakens_a_probe_that_arches_the_funnel(case, stand_in_runs):
    monkeypatch = stand_in_runs
    # cohesion at its probe (5e4) arches the funnel; at 0.3 x probe it flows: the repose point is
    # measured there and the response taken per unit of cohesion, instead of being dropped
    calls = []

    def fake_sweep(c, settings, name, plan, *, resolution, jobs, replicates, timeout_s):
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


def _noisy(name, at_points, se, **kw):
    r = _response(name, at_points, **kw)
    r.at_points_se = np.asarray(se, float)
    return r


def test_the_explained_share_has_an_interval_that_widens_with_the_noise():
    R = np.array([1.0, 2.0, -1.0, 0.5])
    residual = 2.0 * R
    # well resolved: a residual 40 sigma large, a response known to 1 %
    sharp, *_ = diag_mod.rank(residual, np.full(4, 0.05), list("abcd"), [_noisy("a", R, 0.01 * np.abs(R))])
    # the same numbers with a response as uncertain as it is large and a residual of ~2 sigma
    vague, *_ = diag_mod.rank(residual, np.full(4, 1.5), list("abcd"), [_noisy("a", R, np.abs(R))])
    s, v = sharp[0], vague[0]
    assert s["explained"] == pytest.approx(1.0) == v["explained"]  # the point estimate is the same
    assert s["explained_lo"] > 0.95 and s["resolved_points"] == 4
    assert v["explained_lo"] < s["explained_lo"] - 0.3 and v["resolved_points"] == 0  # |R| = SE: unresolved
    assert v["explained_lo"] <= v["explained"] and s["explained_lo"] <= s["explained_hi"] <= 1.0


def _verdict_of(ranking, responses, measured, model_pred, mixtures):
    by_effect = {r.effect: (r.at_points, r.by_observable) for r in responses}
    given = diag_mod.Given(measured, model_pred, mixtures, {})
    return diag_mod._verdict(ranking, by_effect, 30.0, given, "baseline")


def test_two_effects_whose_intervals_overlap_cannot_be_separated_and_the_unmeasured_angle_would():
    # cohesion and rolling resistance shift the three bulk PFs alike; only the angle, not measured,
    # differs: cohesion raises it by 2 deg, rolling by 8 deg (the hidden-rolling twin)
    mixtures = ["1:0", "1:1", "0:1"]
    R_coh = np.array([-0.010, -0.012, -0.008])
    R_rol = np.array([-0.011, -0.011, -0.009])
    coh = _noisy("cohesion", R_coh, [0.003] * 3)
    rol = _noisy("rolling_resistance", R_rol, [0.003] * 3)
    coh.by_observable = {"bulk_pf": R_coh, "repose_deg": np.array([np.nan, np.nan, 2.0])}
    rol.by_observable = {"bulk_pf": R_rol, "repose_deg": np.array([np.nan, np.nan, 8.0])}
    residual = 1.0 * R_rol
    ranking, *_ = diag_mod.rank(residual, np.full(3, 0.002), [f"{m} bulk_pf" for m in mixtures], [coh, rol])
    measured = {(m, "bulk_pf") for m in mixtures}
    model = {**{(m, "bulk_pf"): (0.60, 0.0) for m in mixtures}, ("0:1", "repose_deg"): (20.0, 0.5)}
    verdict, sentence, _ = _verdict_of(ranking, [coh, rol], measured, model, mixtures)
    assert verdict == "ambiguous", sentence
    assert "cannot separate" in sentence and "the angle of repose of 0:1" in sentence
    # both predictions at their fitted strengths, and how well the angle must be known
    a = {r["effect"]: r["scale_used"] for r in ranking}
    assert f"{20.0 + a['cohesion'] * 2.0:.3g}" in sentence and f"{20.0 + a['rolling_resistance'] * 8.0:.3g}" in sentence


def test_the_separating_measurement_is_never_one_already_given():
    mixtures = ["1:0", "0:1"]
    R1, R2 = np.array([-0.01, -0.01]), np.array([-0.01, -0.011])
    e1, e2 = _noisy("e1", R1, [0.002] * 2), _noisy("e2", R2, [0.002] * 2)
    # they differ most in the angle of 0:1, which the user measured: the tap density of 1:0 is named
    e1.by_observable = {"repose_deg": np.array([0.0, 1.0]), "tap_pf": np.array([0.0, 0.0])}
    e2.by_observable = {"repose_deg": np.array([0.0, 9.0]), "tap_pf": np.array([0.004, 0.0])}
    ranking, *_ = diag_mod.rank(R1, np.full(2, 0.002), ["1:0 bulk_pf", "0:1 bulk_pf"], [e1, e2])
    measured = {("1:0", "bulk_pf"), ("0:1", "bulk_pf"), ("0:1", "repose_deg")}
    model = {("1:0", "bulk_pf"): (0.6, 0), ("0:1", "bulk_pf"): (0.6, 0), ("0:1", "repose_deg"): (20.0, 0),
             ("1:0", "tap_pf"): (0.65, 0), ("0:1", "tap_pf"): (0.66, 0)}
    verdict, sentence, _ = _verdict_of(ranking, [e1, e2], measured, model, mixtures)
    assert verdict == "ambiguous" and "the tap density of 1:0" in sentence and "angle" not in sentence, sentence


def test_an_effect_whose_response_is_lost_in_the_noise_is_not_the_answer():
    R = np.array([0.01, 0.01, 0.01])
    r = _noisy("a", R, [0.02] * 3)  # each response point is half its SE
    ranking, *_ = diag_mod.rank(3.0 * R, np.full(3, 0.002), list("pqr"), [r])
    verdict, sentence, _ = _verdict_of(ranking, [r], set(), {}, [])
    assert ranking[0]["explained"] > 0.9 and verdict == "unresolved"
    assert "within the runs' noise" in sentence and "--replicates" in sentence


class _OutcomeRuns(_Res):
    """Stand-in runs that say what each point ended in."""

    def __init__(self, arched):
        super().__init__()
        self.arched = arched

    def outcome(self, mixture, observable):
        return "no_flow" if self.arched else "a number"


def test_a_measured_no_flow_counts_for_the_effect_that_arches_the_funnel(tmp_path, stand_in_runs):
    monkeypatch = stand_in_runs
    """The issue's strong-cohesion twin: both funnels arched (no_flow measured), the bulk PFs fall
    alike under cohesion and rolling resistance. Run at its implied strength, cohesion arches the
    funnels and rolling resistance does not (it does not arch a funnel): the outcomes decide."""
    d = tmp_path / "case"
    shutil.copytree(DEM_CASE, d)
    (d / "obs.csv").write_text("mixture,observable,value,uncertainty\n"
                               "1:0,bulk_pf,0.570,0.002\n1:1,bulk_pf,0.588,0.002\n0:1,bulk_pf,0.575,0.002\n"
                               "1:0,repose_deg,no_flow,\n0:1,repose_deg,no_flow,\n")
    case = load_case(d, [d / "obs.csv"])
    drop = {"1:0": 0.030, "1:1": 0.032, "0:1": 0.025}
    calls = []

    def fake_sweep(c, settings, name, plan, *, resolution, jobs, replicates, timeout_s):
        calls.append(name)
        k = settings.effects.get("cohesion", {}).get("cohesion_energy_density", 0.0)
        mu = settings.effects.get("rolling_resistance", {}).get("coefficient", 0.1)
        # per unit: cohesion 5e4 J/m3 and rolling 0.3 lower the PF alike (within 5 %)
        shift = {m: dd * (k / 5e4 + 1.05 * (mu - 0.1) / 0.2) for m, dd in drop.items()}
        pred = {(m, "bulk_pf"): (0.60 - shift[m], 0.002) for m in plan.get("tap", [])}
        return pred, _OutcomeRuns(arched=k > 2e4)

    monkeypatch.setattr(diag_mod, "predict", fake_sweep)
    dg = diag_mod.diagnose(case, candidates=["cohesion", "rolling_resistance"])
    by = {r["effect"]: r for r in dg.ranking}
    assert by["cohesion"]["outcomes_against"] == 0 and by["rolling_resistance"]["outcomes_against"] == 2
    assert "baseline+cohesion-implied" in calls and "baseline+rolling_resistance-implied" in calls
    assert dg.verdict == "explained" and dg.sentence.startswith("cohesion explains"), dg.sentence
    assert "measured outcomes (1:0 no_flow, 0:1 no_flow)" in dg.sentence
    assert any("against the measured outcomes: rolling_resistance" in n for n in dg.notes)


def test_a_model_that_fits_the_numbers_but_not_a_measured_outcome_is_not_within_the_noise(tmp_path, stand_in_runs):
    monkeypatch = stand_in_runs
    d = tmp_path / "case"
    shutil.copytree(DEM_CASE, d)
    (d / "obs.csv").write_text("mixture,observable,value,uncertainty\n1:0,bulk_pf,0.600,0.002\n"
                               "0:1,bulk_pf,0.600,0.002\n0:1,repose_deg,no_flow,\n")
    case = load_case(d, [d / "obs.csv"])

    def fake_sweep(c, settings, name, plan, *, resolution, jobs, replicates, timeout_s):
        return {(m, "bulk_pf"): (0.600, 0.002) for m in plan.get("tap", [])}, _OutcomeRuns(arched=False)

    monkeypatch.setattr(diag_mod, "predict", fake_sweep)
    dg = diag_mod.diagnose(case, candidates=["cohesion"])
    assert dg.verdict == "unexplained" and "not the measured outcomes: 0:1 repose_deg a number" in dg.sentence


def test_the_joint_fit_finds_two_hidden_effects_and_their_strengths():
    """Two effects hidden at once (PSD width moves the PFs, adhesion the PFs the other way and the
    angles): neither alone explains the residual; the bounded joint fit finds both at their
    strengths, and the information criterion prefers the pair to either alone and to all three."""
    R_w = np.array([0.020, 0.015, 0.010, 0.0, 0.0])   # bulk/tap PF up, no angle
    R_a = np.array([-0.008, -0.006, -0.004, 3.0, 4.0])  # PF down, angles up
    R_n = np.array([0.001, -0.002, 0.003, -0.5, 0.2])  # a third, unrelated candidate
    residual = 1.5 * R_w + 0.6 * R_a
    sigma = np.array([0.002, 0.002, 0.002, 0.5, 0.5])
    rs = [_response("psd_width", R_w), _response("adhesion_eepa", R_a), _response("noise", R_n)]
    common = np.ones(5, bool)
    single, *_ = diag_mod.rank(residual, sigma, [f"p{i}" for i in range(5)], rs)
    assert single[0]["explained"] < 0.9  # neither alone
    combos = diag_mod.joint_fits(residual, sigma, rs, common)
    best = combos[0]
    assert sorted(best["effects"]) == ["adhesion_eepa", "psd_width"], combos[:3]
    got = dict(zip(best["effects"], best["implied"]))
    assert got["psd_width"] == pytest.approx(1.5, rel=0.3) and got["adhesion_eepa"] == pytest.approx(0.6, rel=0.3)
    assert best["explained"] > 0.99
    # every scale non-negative and inside the physical range (the responses' range ends at 10 x)
    assert all(0 <= a <= 10 for c in combos for a in c["scales"])


def test_a_pair_ahead_of_one_effect_by_less_than_two_in_aicc_is_said_to_be_no_clear_preference():
    def combo(effects, aicc):
        return {"effects": effects, "aicc": aicc, "explained": 0.9, "implied": [1.0] * len(effects),
                "parameters": ["p"] * len(effects), "units": ["1"] * len(effects)}

    clear = diag_mod.together_text([combo(["a", "b"], 10.0), combo(["a"], 12.5)])
    assert clear.startswith(". Together, by AICc: a (p 1) + b (p 1)") and "not clearly" not in clear
    weak = diag_mod.together_text([combo(["a", "b"], 23.7), combo(["a"], 25.6)])  # the pair twin's margin
    assert "ahead by less than 2: these data do not clearly ask for more than one effect" in weak
    assert diag_mod.together_text([combo(["a"], 5.0), combo(["a", "b"], 6.0)]) == ""  # one effect leads


def test_the_joint_fit_weighs_only_as_many_effects_as_its_points_allow():
    # AICc's small-sample term needs n - k - 1 > 0: two points (the paper case's pure powders'
    # tap PFs) fit no effect together with another, three fit one at a time, four a pair
    R = np.array([1.0, 0.5, -0.3, 0.2])
    rs = [_response("a", R), _response("b", -R[::-1]), _response("c", R ** 2)]
    for n, most in ((2, 0), (3, 1), (4, 2)):
        combos = diag_mod.joint_fits(3.0 * R[:n], np.ones(n), [_response(r.effect, r.at_points[:n]) for r in rs],
                                     np.ones(n, bool))
        assert max(len(c["effects"]) for c in combos) == most == diag_mod.most_combined(n)
        assert all(math.isfinite(c["aicc"]) for c in combos)
    assert diag_mod.most_combined(20) == diag_mod.MAX_COMBINED


def test_the_joint_fit_keeps_each_effect_inside_its_range():
    R = np.array([1.0, 1.0, 1.0, 1.0])
    combos = diag_mod.joint_fits(5.0 * R, np.ones(4), [_response("a", R, hi=2.0)], np.ones(4, bool))
    one = next(c for c in combos if c["effects"] == ["a"])
    assert one["scales"] == [pytest.approx(2.0)] and one["explained"] == pytest.approx(1 - (3.0 / 5.0) ** 2)


def test_an_effect_run_at_its_implied_strength_stays_inside_its_range(case):
    """At the range's edge, now + cap x (probe - now) lands a rounding past it (rolling 0.1 ->
    1.0000000000000002 for a cap of 4.5 probes): the run must be at the edge, not refused as
    input outside the physical range (measured: it stopped a diagnosis with exit status 2)."""
    import pandas as pd

    from packcli.dem.models import load_model

    seen = []

    def run(settings, name, plan):
        seen.append(settings.effects.get("rolling_resistance", {}).get("coefficient"))
        return {}, _OutcomeRuns(arched=False)

    # a residual asking for more rolling than the range allows (6 probes, the cap 4.5): capped at its edge
    R = np.array([0.01, 0.02])
    ranking, *_ = diag_mod.rank(6 * R, np.full(2, 0.001), ["p", "q"], [
        diag_mod.Response("rolling_resistance", "coefficient", "1", 0.0, 1.0, 0.1, 0.3, R, {})])
    entry = ranking[0]
    assert entry["implied"] > 1.0  # the fit asks for more than the range: the cap is what is run
    outcomes = pd.DataFrame([{"mixture": "0:1", "observable": "repose_deg", "outcome": "no_flow"}])
    own, notes = diag_mod.judge_outcomes(load_model(case, "baseline"), [entry], outcomes, run)
    assert seen[-1] == 1.0 and entry["outcomes_against"] == 1 and own[0]["predicted"] == "a number"


# ---------------------------------------------------------------- several effects calibrated together
TRUE = {"cohesion": 2e4, "rolling_resistance": 0.2}
WEIGHT = {"1:0": 1.0, "1:1": 0.6, "0:1": 0.3}  # how strongly each mixture feels cohesion (fines-rich most)


def _strengths(settings):
    return (settings.effects.get("cohesion", {}).get("cohesion_energy_density", 0.0),
            settings.effects.get("rolling_resistance", {}).get("coefficient", 0.0))


def _sweep_of(predict_at):
    """A stand-in sweep: bulk PF and heap angle of each mixture from predict_at(mixture,
    cohesion, rolling)."""
    def sweep(c, settings, name, plan, *, resolution, jobs, replicates, timeout_s):
        k, mu = _strengths(settings)
        pred = {}
        for exp, mixtures in plan.items():
            for m in mixtures:
                bulk, heap = predict_at(m, k, mu)
                if exp == "repose":
                    pred[(m, "repose_deg")] = (heap, 0.1)
                else:  # the tap experiment measures the poured bed too
                    pred[(m, "bulk_pf")], pred[(m, "tap_pf")] = (bulk, 0.001), (bulk + 0.03, 0.001)
        return pred, _Res()
    return sweep


def _joint_case(case, truth, monkeypatch, model=None):
    """The small case with bulk PF and heap measurements made by ``truth`` at TRUE, its runs
    predicted by ``model`` (the truth itself unless given)."""
    rows = ["mixture,observable,value,uncertainty"]
    for m in WEIGHT:
        bulk, heap = truth(m, TRUE["cohesion"], TRUE["rolling_resistance"])
        rows += [f"{m},bulk_pf,{bulk},0.004", f"{m},repose_deg,{heap},1.0"]
    (case.root / "measurements.csv").write_text("\n".join(rows) + "\n")
    monkeypatch.setattr(cal_mod, "predict", _sweep_of(model or truth))
    return load_case(case.root)


def test_two_effects_calibrated_together_recover_both_with_their_correlation(case, monkeypatch):
    # cohesion loosens the bed (most in the fines-rich mixture) and raises the heap a little;
    # rolling resistance raises the heap (most in the coarse one) and loosens the bed a little;
    # both responses bend (powers below one): the joint fit must find both strengths
    def predict_at(m, k, mu):
        w = WEIGHT[m]
        bulk = 0.62 - 0.05 * w * (k / 5e4) ** 0.7 - 0.01 * mu
        heap = 15.0 + 25.0 * (1.2 - w) * mu**0.8 + 3.0 * w * (k / 5e4)
        return bulk, heap

    c = cal_mod.calibrate(_joint_case(case, predict_at, monkeypatch), "baseline",
                          ["cohesion", "rolling_resistance"], ["bulk_pf", "repose_deg"], max_evals=20)
    got = {f.effect: f for f in c.fitted}
    assert got["cohesion"].value == pytest.approx(TRUE["cohesion"], rel=0.05), c.evaluations
    assert got["rolling_resistance"].value == pytest.approx(TRUE["rolling_resistance"], rel=0.05)
    assert all(0 < f.sigma < f.value for f in c.fitted)  # uncertainties known, and smaller than the values
    r = np.array(c.correlation)
    assert r.shape == (2, 2) and np.allclose(np.diag(r), 1.0) and abs(r[0, 1]) < 0.95
    assert len(c.evaluations) <= 20
    from packcli.dem.models import load_model

    m = load_model(case, c.model)  # the file holds both values, as fitted
    assert m.effects == {"cohesion": {"cohesion_energy_density": got["cohesion"].value},
                         "rolling_resistance": {"coefficient": got["rolling_resistance"].value}}
    assert c.z_rmse["calibration"]["after"] < 0.1 * c.z_rmse["calibration"]["before"]


def test_two_effects_the_data_cannot_tell_apart_show_it_in_their_correlation(case, monkeypatch):
    # both effects move every point through one combination of them only: any pair on a line
    # fits; the fit must not report two sharp values
    def predict_at(m, k, mu):
        x = k / 5e4 + mu / 0.3
        return 0.62 - 0.03 * WEIGHT[m] * x, 15.0 + 5.0 * WEIGHT[m] * x

    c = cal_mod.calibrate(_joint_case(case, predict_at, monkeypatch), "baseline",
                          ["cohesion", "rolling_resistance"], ["bulk_pf", "repose_deg"], max_evals=12)
    corr = c.correlation[0][1]
    assert (math.isnan(corr) and any("do not tell the effects apart" in m for m in c.messages)) or corr < -0.95


def test_the_joint_fit_keeps_to_its_budget_of_sweeps(case, monkeypatch):
    def predict_at(m, k, mu):
        return 0.62 - 0.05 * WEIGHT[m] * (k / 5e4) ** 0.5 - 0.02 * mu, 15.0 + 30 * mu**0.5 + 2 * k / 5e4

    c = cal_mod.calibrate(_joint_case(case, predict_at, monkeypatch), "baseline",
                          ["cohesion", "rolling_resistance"], ["bulk_pf", "repose_deg"], max_evals=4)
    assert len(c.evaluations) == 4
    assert any("spent its 4 sweeps" in m for m in c.messages)


def test_a_joint_fit_that_misses_its_points_says_so_and_widens_its_uncertainties(case, monkeypatch):
    # the same responses; then with the 1:1 bed 0.03 off whatever the strengths (a scatter the
    # stated errors do not hold): the fit is as good elsewhere, its chi^2/dof above one, and the
    # uncertainties grow by its square root instead of staying as sharp as a clean fit's
    def clean(m, k, mu):
        w = WEIGHT[m]
        return 0.62 - 0.05 * w * (k / 5e4) ** 0.7 - 0.01 * mu, 15.0 + 25.0 * (1.2 - w) * mu**0.8 + 3.0 * w * (k / 5e4)

    def off(m, k, mu):
        bulk, heap = clean(m, k, mu)
        return bulk + (0.03 if m == "1:1" else 0.0), heap

    fits = {name: cal_mod.calibrate(_joint_case(case, clean, monkeypatch, model), "baseline",
                                    ["cohesion", "rolling_resistance"], ["bulk_pf", "repose_deg"], max_evals=20)
            for name, model in (("clean", clean), ("off", off))}
    assert not any("chi^2/dof" in m for m in fits["clean"].messages)
    assert any("chi^2/dof" in m and "scaled" in m for m in fits["off"].messages)
    assert fits["off"].fitted[0].sigma > 2 * fits["clean"].fitted[0].sigma


def test_the_joint_fit_finds_both_effects_when_every_sweep_scatters(case, monkeypatch):
    # the first test's responses, each sweep's every point drawn afresh about them with 0.75 (beds)
    # and 1.5 (heaps) of the measurement's sigma, as a DEM sweep scatters (benchmarks/
    # joint_fit_noise.py): the fit must not be steered by single sweeps' luck. Issue #14's bar,
    # both strengths within 30 %, on at least 5 of 6 draws of the runs' noise; and each within three
    # of its stated errors (the errors hold the runs' scatter)
    def predict_at(m, k, mu):
        w = WEIGHT[m]
        return 0.62 - 0.05 * w * (k / 5e4) ** 0.7 - 0.01 * mu, 15.0 + 25.0 * (1.2 - w) * mu**0.8 + 3.0 * w * (k / 5e4)

    _joint_case(case, predict_at, monkeypatch)  # the measurements, made by the responses at TRUE
    found, z = 0, []
    for draw in range(6):
        def sweep(c, settings, name, plan, *, resolution, jobs, replicates, timeout_s, draw=draw):
            k, mu = _strengths(settings)
            rng = np.random.default_rng([draw, int(k), int(round(mu * 1e9))])
            pred = {}
            for exp, mixtures in plan.items():
                for m in mixtures:
                    bulk, heap = predict_at(m, k, mu)
                    if exp == "repose":
                        pred[(m, "repose_deg")] = (heap + rng.normal(0, 1.5), 1.5)
                    else:
                        pred[(m, "bulk_pf")] = (bulk + rng.normal(0, 0.003), 0.003)
                        pred[(m, "tap_pf")] = (bulk + 0.03 + rng.normal(0, 0.003), 0.003)
            return pred, _Res()

        monkeypatch.setattr(cal_mod, "predict", sweep)
        c = cal_mod.calibrate(load_case(case.root), "baseline", ["cohesion", "rolling_resistance"],
                              ["bulk_pf", "repose_deg"], max_evals=20)
        got = {f.effect: f for f in c.fitted}
        off = [got[e].value / TRUE[e] - 1 for e in TRUE]
        found += all(abs(o) < 0.3 for o in off)
        z += [(got[e].value - TRUE[e]) / got[e].sigma for e in TRUE]
    assert found >= 5, (found, z)
    assert max(abs(v) for v in z) < 3, z



@pytest.mark.parametrize("shape", ["sqrt", "linear"])
def test_diagnose_checks_a_response_at_a_second_strength(case, stand_in_runs, shape):
    # the tapped beds loosen with cohesion as sqrt(k / probe) (or linearly); the measurements are
    # the model's at k = 1.25e4, a quarter of the probe: a linear fit asks for half the probe
    # (sqrt) and is checked there, on its evidence points
    monkeypatch = stand_in_runs
    calls = []
    bend = {"sqrt": math.sqrt, "linear": lambda x: x}[shape]

    def tap_pf(m, k):
        return 0.60 + 0.01 * ["1:0", "1:1", "0:1"].index(m) - 0.04 * bend(k / 5e4)

    def fake_sweep(c, settings, name, plan, *, resolution, jobs, replicates, timeout_s):
        calls.append(name)
        k = settings.effects.get("cohesion", {}).get("cohesion_energy_density", 0.0)
        return {(m, "tap_pf"): (tap_pf(m, k), 0.001) for exp, ms in plan.items() for m in ms if exp == "tap"}, _Res()

    truth = 1.25e4
    (case.root / "measurements.csv").write_text("mixture,observable,value,uncertainty\n" + "".join(
        f"{m},tap_pf,{tap_pf(m, truth):.6f},0.002\n" for m in ("1:0", "1:1", "0:1")))
    monkeypatch.setattr(diag_mod, "predict", fake_sweep)
    d = diag_mod.diagnose(load_case(case.root), candidates=["cohesion"])
    top = d.ranking[0]
    assert calls[-1] == "baseline+cohesion-second"  # run at its fitted strength
    lin = top["linearity"]
    if shape == "sqrt":
        assert top["implied"] == pytest.approx(2.5e4, rel=1e-3)  # what the probe's slope says
        assert lin["ratio"] == pytest.approx(math.sqrt(2), rel=1e-3) and not lin["linear"]
        assert truth < lin["implied_two_strengths"] < top["implied"]  # both strengths come nearer the truth
        assert any("the response bends" in n for n in d.notes)
    else:
        assert lin["ratio"] == pytest.approx(1.0, abs=1e-6) and lin["linear"]
        assert lin["implied_two_strengths"] == pytest.approx(truth, rel=1e-6)
        assert any("linear within the noise" in n for n in d.notes)


def test_a_fit_at_its_probe_strength_needs_no_second_one(case, stand_in_runs):
    monkeypatch = stand_in_runs
    calls = []

    def fake_sweep(c, settings, name, plan, *, resolution, jobs, replicates, timeout_s):
        calls.append(name)
        k = settings.effects.get("cohesion", {}).get("cohesion_energy_density", 0.0)
        return {(m, "tap_pf"): (0.60 - 0.04 * k / 5e4, 0.001) for exp, ms in plan.items() for m in ms
                if exp == "tap"}, _Res()

    (case.root / "measurements.csv").write_text("mixture,observable,value,uncertainty\n" + "".join(
        f"{m},tap_pf,{0.60 - 0.04 * 1.1:.6f},0.002\n" for m in ("1:0", "1:1", "0:1")))
    monkeypatch.setattr(diag_mod, "predict", fake_sweep)
    d = diag_mod.diagnose(load_case(case.root), candidates=["cohesion"])
    assert calls == ["baseline", "baseline+cohesion"] and "linearity" not in d.ranking[0]


@pytest.mark.parametrize("run_error, reps_needed", [(0.012, 2), (0.05, None)])
def test_an_unresolved_response_gets_replicates_until_resolved_or_the_cap(case, stand_in_runs, run_error, reps_needed):
    # each run's own error falls as 1/sqrt(replicates); the cohesion probe moves every tapped bed
    # by -0.03 (the measured beds are 0.15 below the model): with one replicate that is within
    # 2 SE of nothing; with 2 it is resolved (0.012),
    # or never (0.05: the cap of 3 replicates is reached and the verdict says "unresolved")
    monkeypatch = stand_in_runs
    calls = []

    def fake_sweep(c, settings, name, plan, *, resolution, jobs, replicates, timeout_s):
        calls.append((name, replicates))
        k = settings.effects.get("cohesion", {}).get("cohesion_energy_density", 0.0)
        return {(m, "tap_pf"): (0.60 - 0.03 * k / 5e4, run_error / math.sqrt(replicates)) for exp, ms in plan.items()
                for m in ms if exp == "tap"}, _Res()

    (case.root / "measurements.csv").write_text("mixture,observable,value,uncertainty\n" + "".join(
        f"{m},tap_pf,0.45,0.002\n" for m in ("1:0", "1:1", "0:1")))
    monkeypatch.setattr(diag_mod, "predict", fake_sweep)
    d = diag_mod.diagnose(load_case(case.root), candidates=["cohesion"])
    used = max(r for _, r in calls)
    if reps_needed:
        assert used == reps_needed and ("baseline+cohesion", reps_needed) in calls
        assert d.ranking[0]["resolved_points"] == 3 and d.verdict == "explained"
        assert any("ran again with 2" in n for n in d.notes)
    else:
        assert used == diag_mod.MAX_REPLICATES and d.verdict == "unresolved"
        assert any("still resolved on none of its evidence points at 3 replicates" in n for n in d.notes)


def test_every_observable_the_dem_predicts_has_what_the_loop_needs_of_it():
    # one registry line per observable (observables.py): the loop's sentences, weights and synth's
    # noise read it there, so an observable added to MEASURED_BY without them is caught here
    from packcli.dem.experiments import EXPERIMENTS, MEASURED_BY
    from packcli.loop.synth import SYNTHESISED, parse_noise
    from packcli.observables import OBSERVABLES

    assert set(SYNTHESISED) == set(MEASURED_BY) == set(diag_mod.TYPICAL_SIGMA)
    noise = parse_noise([])
    for name, experiment in MEASURED_BY.items():
        o = OBSERVABLES[name]
        assert o.phrase and o.typical_sigma > 0 and name in noise
        assert name in EXPERIMENTS[experiment].observables or name in diag_mod.RATIO_OF_TWO


# ---------------------------------------------------------------- calibrate --dry-run
@pytest.mark.parametrize("effects, bounds", [(["cohesion"], (1e4, 5e5)), (["cohesion", "rolling_resistance"], None)])
def test_calibration_dry_run_prices_the_sweeps_calibrate_makes(case, monkeypatch, effects, bounds):
    # a stand-in for the DEM records every sweep calibrate asks for; the dry run must price the
    # fit's first sweep at the values the optimiser really starts from (scipy's first point, the
    # joint fit's middle of the box), the model itself on every point, and the calibrated model on
    # the points not calibrated on
    calls = []

    def fake_sweep(c, settings, name, plan, *, resolution, jobs, replicates, timeout_s):
        calls.append((name, settings, {e: sorted(m) for e, m in plan.items()}))
        k = settings.effects.get("cohesion", {}).get("cohesion_energy_density", 0.0)
        r = settings.effects.get("rolling_resistance", {}).get("coefficient", 0.0)
        pred = {(m, "repose_deg"): (10.0 + 17.0 * k / 2e5 + 20 * r, 0.5) for m in plan.get("repose", [])}
        pred.update({(m, "tap_pf"): (0.60 - 1e-8 * k, 0.005) for m in plan.get("tap", [])})
        return pred, _Res()

    monkeypatch.setattr(cal_mod, "predict", fake_sweep)
    on = ["repose_deg"] if len(effects) == 1 else ["repose_deg", "tap_pf"]
    plan = cal_mod.calibrate_dry_run(case, "baseline", effects, on, bounds=bounds, max_evals=6)
    assert not calls and not case.results_dir().exists()  # nothing run, nothing written
    cal_mod.calibrate(case, "baseline", effects, on, bounds=bounds, max_evals=6)
    (first_name, first_settings, first_plan), *_ = calls
    for key, value in plan.first_values.items():
        eff, par = key.split(".")
        assert first_settings.effects[eff][par] == pytest.approx(value, rel=1e-12)
    assert {plan.first.models[f.run_id] for f in plan.first.forecasts} == {first_name}
    def points(dry):
        return sorted((f.experiment, f.mixture) for f in dry.forecasts)

    def plan_points(p, leave_out=None):
        return sorted((e, m) for e, ms in p.items() for m in ms if m not in (leave_out or {}).get(e, []))

    assert points(plan.first) == plan_points(first_plan)
    # after the fit: the model itself on every measured point, then the calibrated model's sweep,
    # whose calibration points are the best evaluation's runs (taken, not run again)
    before, after = calls[-2], calls[-1]
    assert {plan.before.models[f.run_id] for f in plan.before.forecasts} == {before[0]} == {"baseline"}
    assert points(plan.before) == plan_points(before[2])
    assert {plan.validation.models[f.run_id] for f in plan.validation.forecasts} <= {after[0]}
    assert points(plan.validation) == plan_points(after[2], leave_out=first_plan)
    assert plan.evaluations == 6 and len(calls) - 2 <= plan.evaluations


def test_calibration_dry_run_first_point_is_scipys():
    from scipy.optimize import minimize_scalar

    seen = []

    def f(u):
        seen.append(u)
        raise StopIteration

    with pytest.raises(StopIteration):
        minimize_scalar(f, bounds=(math.log10(2e-4), math.log10(2e-3)), method="bounded")
    assert cal_mod.first_values([(2e-4, 2e-3)]) == [pytest.approx(10.0 ** seen[0], rel=1e-12)]


def test_seeds_at_named_points_reach_every_sweep_a_calibration_makes_and_its_price(case, monkeypatch):
    # more seeds at a cheap, noisy calibration point (here the 0:1 heap): every sweep calibrate
    # asks for carries them, and its dry run prices that many runs there and one elsewhere
    from packcli.dem.sweep import SeedsPerPoint

    seeds = SeedsPerPoint(1, (("repose", "0:1", 3),))
    seen = []
    sweep = _rising_heap(1e5)

    def recording(c, settings, name, plan, *, replicates, **kw):
        seen.append(replicates)
        return sweep(c, settings, name, plan, replicates=replicates, **kw)

    monkeypatch.setattr(cal_mod, "predict", recording)
    cal_mod.calibrate(case, "baseline", "cohesion", ["repose_deg"], bounds=(1e4, 5e5), max_evals=4, replicates=seeds)
    assert seen and all(r is seeds for r in seen)
    plan = cal_mod.calibrate_dry_run(case, "baseline", "cohesion", ["repose_deg"], bounds=(1e4, 5e5), max_evals=4,
                                     replicates=seeds)
    assert sorted((f.mixture, f.seed) for f in plan.first.forecasts) == [("0:1", 1), ("0:1", 2), ("0:1", 3)]
    per_point = {}
    for f in plan.before.forecasts:
        per_point[(f.experiment, f.mixture)] = per_point.get((f.experiment, f.mixture), 0) + 1
    assert per_point[("repose", "0:1")] == 3 and {n for p, n in per_point.items() if p != ("repose", "0:1")} == {1}
