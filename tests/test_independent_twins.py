"""Twins the model did not make (issue #14 item 6): measurements synthesised by truth runs in
another LIGGGHTS model form than every candidate's — rolling resistance by ``epsd2`` against
the ``cdt`` candidate, cohesion by ``sjkr2`` against ``sjkr`` ([dem.contact] rolling_model,
cohesion_model) — a truth with no hidden effect, and one with two. diagnose must rank the hidden
effect first or say that it cannot separate it from another; it must never give the verdict to
the wrong effect. Real runs on the small case at quick; the model's and its probes' runs are
shared by the twins (one case), each truth runs on seeds of its own (synth: 1000+).

Measured when written (seed 5; bulk and tap PF of every mixture, heaps of the pure powders):
hidden rolling (epsd2, 0.4) -> cohesion 76 % (60-89 %), rolling 45 % (23-69 %), "cannot
separate", the 1:1 heap would (9.6 against 15 deg); hidden weak cohesion (sjkr2, 1e4 J/m3) ->
cohesion 64 % (47-79 %) first, rolling 50 %, "cannot separate"; hidden rolling (0.4) poured as a
rain of 0.25 -> chi2/N 3.0 (the denser pour offsets the loosening), rolling 64 % first, cohesion
40 %, "cannot separate"; no hidden effect -> chi2/N 1.3, within the noise; both hidden in the
candidates' own forms (cohesion 2e4, rolling 0.3), with the 1:1 heap -> the joint fit's best by
AICc is the pair (cohesion 4.0e4, rolling 0.22; cohesion alone: AICc 25.6); the pair calibrated
together (calibrate --add cohesion,rolling_resistance) lowers both errors and trades the two off
(correlation -0.89), at cohesion 5.1e4 +- 2.9e4 and rolling 0.11 +- 0.08.
The case (a copy of tests/data/dem_case) is shared with tests/test_twins.py.
"""

import json

import pytest

from packcli.cli import main

pytestmark = pytest.mark.liggghts

TRUTHS = {
    "rolling_resistance": '[contact]\nrolling_model = "epsd2"\n[effects.rolling_resistance]\ncoefficient = 0.4\n',
    "cohesion": '[contact]\ncohesion_model = "sjkr2"\n[effects.cohesion]\ncohesion_energy_density = 1e4\n',
    "none": "",
    "pair": "[effects.rolling_resistance]\ncoefficient = 0.3\n[effects.cohesion]\ncohesion_energy_density = 2e4\n",
    # another pour: the candidates' own rolling model, but poured as a more dilute rain than the
    # model pours (model files' [pour]; 0.35 is the model's insertion fraction)
    "rolling_pour": "[effects.rolling_resistance]\ncoefficient = 0.4\n[pour]\ninsert_volume_fraction = 0.25\n",
}
CANDIDATES = "cohesion,rolling_resistance,wall_friction"


@pytest.fixture(scope="module")
def twin_case(shared_twin_case):
    d = shared_twin_case
    for name, text in TRUTHS.items():
        (d / "models" / f"truth_{name}.toml").write_text(f'[model]\ndescription = "truth: {name}"\n{text}')
    return d


# heaps of the pure powders only, as the paper measured them (the 1:1 heap is the dearest run)
PURE_HEAPS = "1:0,0:1"


def diagnosis(case, truth, heaps=PURE_HEAPS):
    from click.testing import CliRunner

    runner = CliRunner()
    data = case / f"synth_{truth}.csv"
    res = runner.invoke(main, ["synth", str(case), "--truth", f"truth_{truth}", "--seed", "5", "-o", str(data),
                               "--mixtures", "1:0,1:1,0:1", "--repose-mixtures", heaps, "--jobs", "2"])
    assert res.exit_code == 0, res.output
    assert {l.split(",")[0] for l in data.read_text().splitlines() if ",repose_deg," in l} <= set(heaps.split(","))
    res = runner.invoke(main, ["diagnose", str(case), "--measurements", str(data), "--candidates", CANDIDATES,
                               "--jobs", "2", "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


@pytest.mark.parametrize("truth, hidden", [("rolling_resistance", "rolling_resistance"), ("cohesion", "cohesion"),
                                           ("rolling_pour", "rolling_resistance")])
def test_an_effect_hidden_in_another_model_form_is_found_or_declared_inseparable(twin_case, truth, hidden):
    from scipy.stats import chi2

    d = diagnosis(twin_case, truth)
    # the model misses the truth beyond the noise: chi^2 this large on N points has p < 1 % (the
    # pour twin's dilute rain packs denser and offsets most of the rolling's loosening: chi2/N 3.0
    # there, 7-8 for the others)
    n = len(d["points"])
    assert chi2.sf(d["chi2_per_point"] * n, n) < 0.01, d["chi2_per_point"]
    top = d["ranking"][0]
    if d["verdict"] == "explained":
        assert top["effect"] == hidden, d["sentence"]
    else:
        assert d["verdict"] == "ambiguous", d["sentence"]
        named = d["sentence"].split(" explain the misfit alike")[0]
        assert hidden in named and "cannot separate" in d["sentence"], d["sentence"]
    # every share comes with its interval, and the noise is counted: none claims to be exact
    assert all(r["explained_lo"] <= r["explained"] <= r["explained_hi"] for r in d["ranking"])
    assert any(r["explained_hi"] - r["explained_lo"] > 0.05 for r in d["ranking"])


def test_no_hidden_effect_is_within_the_noise_or_no_candidate(twin_case):
    d = diagnosis(twin_case, "none")
    assert d["verdict"] in ("within_noise", "unexplained"), d["sentence"]


def test_two_hidden_effects_are_found_together_by_the_joint_fit(twin_case):
    # the mixture's heap is the evidence that tells the pair apart: with the pure powders' heaps
    # only, cohesion alone and the pair tie (AICc 21.9 and 22.2, measured)
    d = diagnosis(twin_case, "pair", heaps="1:0,1:1,0:1")
    best = d["combinations"][0]
    assert sorted(best["effects"]) == ["cohesion", "rolling_resistance"], d["combinations"][:3]
    singles = [c["aicc"] for c in d["combinations"] if len(c["effects"]) == 1]
    assert best["aicc"] < min(singles)
    assert "Together, by AICc: cohesion" in d["sentence"] or "Together, by AICc: rolling" in d["sentence"]


def test_two_hidden_effects_calibrated_together_trade_off_and_lower_both_errors(twin_case):
    """The joint calibration (issue #14 item 4) on the pair twin, over real runs: cohesion and
    rolling fitted together on the poured beds and the pure powders' heaps (the 1:1 heap, the
    dearest run, left out); the tapped beds are the validation.

    What holds (measured when written): both errors fall (RMS of residual/sigma 5.6 -> 1.3 on
    the calibration points, 4.3 -> 0.9 on the tapped beds), and the two strengths come out
    strongly anti-correlated (-0.89): both loosen the bed and steepen the heap, so more of one
    stands for less of the other. What does not: the strengths are not within the 30 % the issue
    asks (cohesion 5.1e4 for 2e4, rolling 0.11 for 0.3). Measured why: the model run at the
    truth's own strengths, on its own seed, misses the truth's points by chi^2 = 381 on 6 (its
    heaps 25, 21, 6 deg against the truth's 12, 15, 17 deg): one realisation of this small case
    scatters more than its stated errors, and the fit says so (chi^2/dof above one, uncertainties
    scaled up)."""
    import tomllib

    from click.testing import CliRunner

    full = twin_case / "synth_pair.csv"
    runner = CliRunner()
    res = runner.invoke(main, ["synth", str(twin_case), "--truth", "truth_pair", "--seed", "5", "-o", str(full),
                               "--mixtures", "1:0,1:1,0:1", "--jobs", "2"])
    assert res.exit_code == 0, res.output
    data = twin_case / "synth_pair_pure_heaps.csv"
    data.write_text("".join(line for line in full.read_text().splitlines(keepends=True)
                            if not line.startswith("1:1,repose_deg,")))
    res = runner.invoke(main, ["calibrate", str(twin_case), "--measurements", str(data),
                               "--add", "cohesion,rolling_resistance", "--on", "bulk_pf,repose_deg", "--jobs", "2",
                               "--max-evals", "6"])  # the default nine found their best by the sixth
    assert res.exit_code == 0, res.output
    effects = tomllib.loads((twin_case / "models" / "baseline_cohesion_rolling_resistance.toml").read_text())["effects"]
    assert set(effects) == {"cohesion", "rolling_resistance"}
    corr = next(float(l.split(":")[-1]) for l in res.output.splitlines() if l.strip().startswith("correlation"))
    # a trade-off: both loosen the bed and steepen the heap, so more of one stands for less of the
    # other (measured -0.89 on this draw of the noise, -0.79 on another)
    assert corr < -0.5, res.output
    z = {l.split()[0]: (float(l.split()[-3].rstrip(",")), float(l.split()[-1]))
         for l in res.output.splitlines() if "residual/sigma" in l}
    assert z["calibration"][1] < 0.5 * z["calibration"][0], res.output
    assert z["validation"][1] < z["validation"][0], res.output
    assert "chi^2/dof" in res.output and "scaled" in res.output, res.output  # the scatter is said
