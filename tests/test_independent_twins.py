"""Twins the model did not make (issue #14 item 6): measurements synthesised by truth runs in
another LIGGGHTS model form than every candidate's — rolling resistance by ``epsd2`` against
the ``cdt`` candidate, cohesion by ``sjkr2`` against ``sjkr`` ([dem.contact] rolling_model,
cohesion_model) — a truth with no hidden effect, and one with two. diagnose must rank the hidden
effect first or say that it cannot separate it from another; it must never give the verdict to
the wrong effect. Real runs on the small case at quick; the model's and its probes' runs are
shared by the twins (one case), each truth runs on seeds of its own (synth: 1000+).

Measured (seed 5; bulk and tap PF of every mixture, heaps of the pure powders on the twins'
24-diameter plate under their 16-diameter tip; each measurement's uncertainty counts the truth's
own scatter): hidden rolling (epsd2, 0.4) -> chi2/N 8.1, cohesion 87 % (76-96 %), rolling 73 %
(54-89 %), "cannot separate"; hidden weak cohesion (sjkr2, 1e4 J/m3) -> chi2/N 6.6, cohesion 72 %
(59-85 %) first, rolling 71 % (51-88 %), "cannot separate"; hidden rolling (0.4) poured as a rain
of 0.25 -> chi2/N 4.1, rolling 79 % (58-95 %) first, cohesion 63 %, "cannot separate"; no hidden
effect -> chi2/N 0.54, within the noise; both hidden in the candidates' own forms (cohesion 2e4,
rolling 0.3) -> cohesion alone 89 % (AICc 19.8), the pair not claimed (23.1); the pair calibrated
together (calibrate --add cohesion,rolling_resistance) in four sweeps lowers both errors but
does not find the pair: cohesion 2.9e4 +- 0.5e4, rolling 0.14 +- 0.07 (correlation -0.58), and
says that its errors are understated (under the case's 8-diameter tip, which the twins' cohesive
heaps grew up to, the same draw had put both within 30 %: 2.6e4 and 0.24).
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


def diagnosis(case, truth):
    from click.testing import CliRunner

    runner = CliRunner()
    data = case / f"synth_{truth}.csv"
    res = runner.invoke(main, ["synth", str(case), "--truth", f"truth_{truth}", "--seed", "5", "-o", str(data),
                               "--mixtures", "1:0,1:1,0:1", "--repose-mixtures", PURE_HEAPS, "--jobs", "2"])
    assert res.exit_code == 0, res.output
    assert {l.split(",")[0] for l in data.read_text().splitlines() if ",repose_deg," in l} <= set(PURE_HEAPS.split(","))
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
    # pour twin's dilute rain packs denser and offsets part of the rolling's loosening: chi2/N 4.1
    # there, 6.6-8.1 for the others)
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


def test_two_hidden_effects_are_not_claimed_where_the_data_cannot_tell_them_from_one(twin_case):
    """Both hidden (cohesion 2e4, rolling 0.3): the issue asks the joint fit to find both. It does
    not, and measured why: on these points (beds of every mixture, the pure powders' heaps), with
    the truth's own scatter counted, cohesion alone explains 89 % (AICc 19.8) and the pair 90 %
    (23.1; 22.6 and 25.5 under the case's 8-diameter tip) — the rolling adds nothing cohesion's
    response does not carry. The 1:1 heap that might tell them apart did not settle within 490 s
    on this plate (on the 16-diameter one, with it, the two tied: 19.3 and 19.6). Nor does the Hausner ratio in place of the tap PF find it:
    cohesion alone is best in 4 of 5 draws of truth and noise with it, 5 of 5 without
    (benchmarks/pair_twin_draws.py, docs/results/pair-twin-draws.csv). What must hold is that
    diagnose says so: the two named as inseparable, the pair not claimed, most of the misfit
    explained — and names the measurement its runs predict that would tell them apart: the
    funnels' discharge, which the heaps' runs time and nobody measured here (measured when
    written: the 1:0 funnel's flow coefficient, 0.87 under cohesion alone, 0.65 under rolling
    alone, each at its fitted strength)."""
    d = diagnosis(twin_case, "pair")
    assert d["verdict"] == "ambiguous", d["sentence"]
    named = d["sentence"].split(" explain the misfit alike")[0]
    assert "cohesion" in named and "rolling_resistance" in named and "cannot separate" in d["sentence"]
    assert "measuring the funnel's flow rate (as its flow coefficient) of" in d["sentence"], d["sentence"]
    best = d["combinations"][0]
    assert set(best["effects"]) & {"cohesion", "rolling_resistance"} and best["explained"] > 0.8, best
    pair = next(c for c in d["combinations"] if sorted(c["effects"]) == ["cohesion", "rolling_resistance"])
    # not claimed: the pair does not lead the best single effect by a clear margin in AICc
    from packcli.loop.diagnose import CLEAR_AICC

    singles = min(c["aicc"] for c in d["combinations"] if len(c["effects"]) == 1)
    assert pair["aicc"] > singles - CLEAR_AICC, d["combinations"][:3]


def test_two_hidden_effects_calibrated_together_lower_both_errors_and_say_what_four_sweeps_cannot(twin_case):
    """The joint calibration (issue #14 item 4) on the pair twin, over real runs: cohesion and
    rolling fitted together on the poured beds and the pure powders' heaps; the tapped beds are
    the validation, four sweeps (the suite's budget).

    What holds (measured, on the twins' 24-diameter plate under their 16-diameter tip, the
    truth's scatter counted): both errors fall (RMS of residual/sigma 4.8 -> 1.3 on the calibration
    points, 3.9 -> 0.8 on the tapped beds), and the fit says that four sweeps did not converge and
    that its errors are understated, and that it misses its points by chi^2/dof = 2.9. What four
    sweeps do not give is the pair's strengths: cohesion 2.9e4 +- 0.5e4 for 2e4 (+44 %), rolling
    0.14 +- 0.07 for 0.3 (-53 %), correlation -0.58 (with 6 sweeps 3.1e4 and 0.14, -0.84; with 8
    2.9e4 and 0.17, -0.93). On a stand-in that scatters as these runs do (benchmarks/
    joint_fit_noise.py, 48 draws) four sweeps put both within 30 % on 1 draw, their stated 99 %
    region held the truth on 46 % and their correlation was below -0.5 on 52 %; twenty sweeps put
    both within 30 % on 94 % and the region held the truth on 98 %. (Under the case's 8-diameter
    tip, which these cohesive heaps grew up to, this draw had put both within 30 %: 2.6e4, 0.24,
    correlation -0.97 — the luck of one draw, which the test no longer asserts.)"""
    import tomllib

    from click.testing import CliRunner

    data = twin_case / "synth_pair_calibration.csv"
    runner = CliRunner()
    res = runner.invoke(main, ["synth", str(twin_case), "--truth", "truth_pair", "--seed", "5", "-o", str(data),
                               "--mixtures", "1:0,1:1,0:1", "--repose-mixtures", PURE_HEAPS, "--jobs", "2"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(main, ["calibrate", str(twin_case), "--measurements", str(data),
                               "--add", "cohesion,rolling_resistance", "--on", "bulk_pf,repose_deg", "--jobs", "2",
                               "--max-evals", "4"])
    assert res.exit_code == 0, res.output
    effects = tomllib.loads((twin_case / "models" / "baseline_cohesion_rolling_resistance.toml").read_text())["effects"]
    assert set(effects) == {"cohesion", "rolling_resistance"}
    assert "correlation" in res.output, res.output
    z = {l.split()[0]: (float(l.split()[-3].rstrip(",")), float(l.split()[-1]))
         for l in res.output.splitlines() if "residual/sigma" in l}
    assert z["calibration"][1] < 0.5 * z["calibration"][0], res.output
    assert z["validation"][1] < z["validation"][0], res.output
    assert "chi^2/dof" in res.output and "scaled" in res.output, res.output  # the scatter is said
    # and that four sweeps are not a converged fit, whose errors they understate
    assert "spent its 4 sweeps" in res.output and "understate the error" in res.output, res.output
