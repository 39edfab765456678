"""Hidden-effect twins, the mission's test: data synthesised from a truth model that contains an
effect the baseline lacks; the baseline fails beyond the noise, diagnose ranks the hidden effect
first, and calibrating it recovers its strength and lowers the validation error. Real LIGGGHTS
runs on the small DEM case at quick resolution; truth and model runs never share seeds (truth:
1000+). The truth here is the candidates' own code; tests/test_independent_twins.py has truths
the candidates did not make."""

import json

import pytest

from packcli.cli import main

pytestmark = pytest.mark.liggghts

TRUTH_STRENGTH = {"cohesion": 6e4}
TWINS = {
    # hidden effect: (truth model file, calibrate on, validate on)
    "cohesion": ("[effects.cohesion]\ncohesion_energy_density = 6e4\n", "bulk_pf", ("tap_pf",)),
}
# The same-code rolling twin (rolling 0.4, calibrated on repose_deg) gave way to the independent
# twins (tests/test_independent_twins.py: rolling by epsd2 against the cdt candidate), which ask
# diagnose the harder question in a third of the time; this one keeps calibrate end to end.


@pytest.fixture
def twin_case(shared_twin_case):
    # the case the independent twins use too: the model's and its probes' runs are shared
    d = shared_twin_case
    for name, (text, _, _) in TWINS.items():
        (d / "models" / f"same_{name}.toml").write_text(f'[model]\ndescription = "truth: hidden {name}"\n{text}')
    return d


# Measured (seed 5, the twins' 24-diameter plate, the truth's scatter in each uncertainty):
# cohesion explains 96 % (90-100 %), implied 6.3e4 J/m3, and is calibrated on the poured beds to
# 6.5e4 +- 0.3e4 for 6e4; the RMS of residual/sigma falls 5.0 -> 0.45 on the calibration points
# and 5.2 -> 0.49 on the validation's (the tap PFs 6.3 -> 0.7 points RMSE). The truth's heaps at
# this strength did not settle within the case's 1 s cap on that plate, under the 8-diameter tip
# the twins had then (not_settled: no angle is
# measured, the validation is the tapped beds), so the truth pours none: its two heaps ran to the
# cap for nothing, 225 of 411 s of its runs (benchmarks/suite_runs.py). On the 16-diameter
# plate they formed, and the 0:1 heap missed by 8.5 deg after against 0.5 before (a heap of a few
# hundred spheres, docs/results/heap-plate-size.csv). The halving the mission asks holds on these points.
@pytest.mark.parametrize("hidden", list(TWINS))
def test_hidden_effect_is_found_and_recovered(twin_case, runner, hidden):
    _, cal_on, validate_on = TWINS[hidden]
    observables = (*validate_on, cal_on)  # in this order: synth draws the noise in it (as measured)
    data = twin_case / f"synth_same_{hidden}.csv"
    res = runner.invoke(main, ["synth", str(twin_case), "--truth", f"same_{hidden}", "--seed", "5", "-o", str(data),
                               "--mixtures", "1:0,1:1,0:1", "--observables", ",".join(observables), "--jobs", "2"])
    assert res.exit_code == 0, res.output + str(res.stderr)
    rows = [l.split(",") for l in data.read_text().splitlines() if l and not l.startswith(("#", "mixture,"))]
    assert {r[1] for r in rows} == set(observables) and len(rows) == 3 * len(observables), rows
    candidates = "cohesion,rolling_resistance"
    res = runner.invoke(main, ["diagnose", str(twin_case), "--measurements", str(data), "--candidates", candidates,
                               "--jobs", "2", "--json"])
    assert res.exit_code == 0, res.output + str(res.stderr)
    d = json.loads(res.output)
    # the baseline fails beyond the noise ...
    assert d["chi2_per_point"] > 4
    # ... and the hidden effect is ranked first, explaining most of the misfit, inside its range
    assert d["ranking"][0]["effect"] == hidden, d["ranking"]
    assert d["verdict"] == "explained" and d["ranking"][0]["explained"] > 0.5 and d["ranking"][0]["in_range"]
    res = runner.invoke(main, ["calibrate", str(twin_case), "--measurements", str(data), "--add", hidden,
                               "--on", cal_on, "--jobs", "2"])
    assert res.exit_code == 0, res.output + str(res.stderr)
    z = {l.split()[0]: (float(l.split()[-3].rstrip(",")), float(l.split()[-1]))
         for l in res.output.splitlines() if "residual/sigma" in l}
    before, after = z["calibration"]
    assert after <= 0.5 * before, res.output
    before, after = z["validation"]
    assert after <= 0.5 * before, res.output  # halves, as the mission asks
    model = twin_case / "models" / f"baseline_{hidden}.toml"
    import tomllib

    value = next(iter(tomllib.loads(model.read_text())["effects"][hidden].values()))
    assert value == pytest.approx(TRUTH_STRENGTH[hidden], rel=0.15), res.output
    # the ledger keeps calibration and validation apart
    hist = runner.invoke(main, ["history", str(twin_case), "--json"])
    subsets = {r["subset"] for r in json.loads(hist.output)}
    assert {"calibration", "validation"} <= subsets
