"""Twins the model did not make (issue #14 item 6): measurements synthesised by truth runs in
another LIGGGHTS model form than every candidate's — rolling resistance by ``epsd2`` against
the ``cdt`` candidate, cohesion by ``sjkr2`` against ``sjkr`` ([dem.contact] rolling_model,
cohesion_model) — a truth with no hidden effect, and one with two. diagnose must rank the hidden
effect first or say that it cannot separate it from another; it must never give the verdict to
the wrong effect. Real runs on the small case at quick; the model's and its probes' runs are
shared by the twins (one case), each truth runs on seeds of its own (synth: 1000+).

Measured when written (seed 5): hidden rolling (epsd2, 0.4) -> cohesion 73 % (57-86 %), rolling
36 % (19-58 %), "cannot separate"; hidden weak cohesion (sjkr2, 1e4 J/m3) -> cohesion 61 %
(45-75 %) first, rolling 37 %, "cannot separate"; no hidden effect -> chi2/N 1.3, within the
noise; both hidden in the candidates' own forms (cohesion 2e4, rolling 0.3) -> the joint fit's
best by AICc is the pair (cohesion 4.0e4, rolling 0.22; each alone: AICc 25.6 and more).
"""

import json
import shutil

import pytest

from packcli.cli import main

pytestmark = pytest.mark.liggghts

TRUTHS = {
    "rolling_resistance": '[contact]\nrolling_model = "epsd2"\n[effects.rolling_resistance]\ncoefficient = 0.4\n',
    "cohesion": '[contact]\ncohesion_model = "sjkr2"\n[effects.cohesion]\ncohesion_energy_density = 1e4\n',
    "none": "",
    "pair": "[effects.rolling_resistance]\ncoefficient = 0.3\n[effects.cohesion]\ncohesion_energy_density = 2e4\n",
}
CANDIDATES = "cohesion,rolling_resistance,wall_friction"


@pytest.fixture(scope="module")
def twin_case(tmp_path_factory, liggghts):
    from conftest import DEM_CASE

    d = tmp_path_factory.mktemp("independent") / "case"
    shutil.copytree(DEM_CASE, d)
    (d / "models").mkdir()
    for name, text in TRUTHS.items():
        (d / "models" / f"truth_{name}.toml").write_text(f'[model]\ndescription = "truth: {name}"\n{text}')
    return d


def diagnosis(case, truth):
    from click.testing import CliRunner

    runner = CliRunner()
    data = case / f"synth_{truth}.csv"
    res = runner.invoke(main, ["synth", str(case), "--truth", f"truth_{truth}", "--seed", "5", "-o", str(data),
                               "--mixtures", "1:0,1:1,0:1", "--jobs", "2"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(main, ["diagnose", str(case), "--measurements", str(data), "--candidates", CANDIDATES,
                               "--jobs", "2", "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


@pytest.mark.parametrize("hidden", ["rolling_resistance", "cohesion"])
def test_an_effect_hidden_in_another_model_form_is_found_or_declared_inseparable(twin_case, hidden):
    d = diagnosis(twin_case, hidden)
    assert d["chi2_per_point"] > 4  # the model misses the truth beyond the noise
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
    d = diagnosis(twin_case, "pair")
    best = d["combinations"][0]
    assert sorted(best["effects"]) == ["cohesion", "rolling_resistance"], d["combinations"][:3]
    singles = [c["aicc"] for c in d["combinations"] if len(c["effects"]) == 1]
    assert best["aicc"] < min(singles)
    assert "Together, by AICc: cohesion" in d["sentence"] or "Together, by AICc: rolling" in d["sentence"]
