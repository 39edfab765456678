"""Rules of the loop that no real run can provoke on demand: the DEM sweeps are replaced by a
stand-in whose answers are known, to check what calibrate and diagnose do with them."""

import shutil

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
    def fake_sweep(c, settings, name, plan, resolution, jobs, replicates):
        k = settings.effects.get("cohesion", {}).get("cohesion_energy_density", 0.0)
        pred = {}
        for exp, mixtures in plan.items():
            for m in mixtures:
                if exp == "repose" and k < 2e5:
                    pred[(m, "repose_deg")] = (10.0 + 17.0 * k / 2e5, 0.5)
                if exp == "tap":
                    pred[(m, "tap_pf")] = (0.60, 0.005)
        return pred, _Res()

    monkeypatch.setattr(cal_mod, "_sweep", fake_sweep)
    c = cal_mod.calibrate(case, "baseline", "cohesion", ["repose_deg"], bounds=(1e4, 5e5), max_evals=12)
    assert c.value < 2e5
    assert c.value > 1e5  # it still goes as far as the runs allow (the angle is best near 2e5)
    assert any("counts as infeasible" in m for m in c.messages)


def test_diagnose_weakens_a_probe_that_arches_the_funnel(case, monkeypatch):
    # cohesion at its probe (5e4) arches the funnel; at 0.3 x probe it flows: the repose point is
    # measured there and the response taken per unit of cohesion, instead of being dropped
    calls = []

    def fake_sweep(c, settings, name, plan, resolution, jobs, replicates):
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

    monkeypatch.setattr(diag_mod, "_sweep", fake_sweep)
    d = diag_mod.diagnose(case, candidates=["cohesion"])
    assert [n for n, _ in calls] == ["baseline", "baseline+cohesion", "baseline+cohesion+weak1"]
    assert calls[2][1] == {"repose": ["0:1"]}  # only the point that gave no number is rerun
    assert set(d.points.observable) == {"tap_pf", "repose_deg"}
    assert d.ranking[0]["points_used"] == 4
    assert any("measured there at cohesion_energy_density = 1.5e+04 J/m3" in n for n in d.notes)
