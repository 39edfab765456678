"""synth's measurements: a value is the mean of the truth's repeats (--replicates, as a laboratory
averages repeated tests), and the file says how many; its uncertainty counts the truth's own
scatter. Real runs of the test case's poured beds."""

import json
import shutil

import numpy as np
import pytest

from packcli.cli import main

from conftest import DEM_CASE

pytestmark = pytest.mark.liggghts


def test_a_synthesised_value_is_the_mean_of_the_truths_repeats(runner, tmp_path, liggghts):
    case = tmp_path / "case"
    shutil.copytree(DEM_CASE, case)
    out = tmp_path / "synth.csv"
    res = runner.invoke(main, ["synth", str(case), "--truth", "baseline", "--observables", "bulk_pf",
                               "--mixtures", "0:1", "--replicates", "3", "--noise", "0", "-o", str(out), "--jobs", "2"])
    assert res.exit_code == 0, res.output
    rows = [l.split(",") for l in out.read_text().splitlines() if l.startswith("0:1,")]
    assert len(rows) == 1 and rows[0][1] == "bulk_pf"
    value, uncertainty = float(rows[0][2]), float(rows[0][3])
    assert "replicates=3" in out.read_text().splitlines()[0]
    runs = [json.loads(p.read_text()) for p in (case / "results" / "dem").rglob("status.json")]
    beds = [st["result"] for st in runs if st["status"] == "finished"]
    assert len(beds) == 3
    pf = np.array([b["bulk_pf"] for b in beds])
    assert value == pytest.approx(pf.mean(), abs=1e-6)  # no noise drawn: the mean itself
    # no noise drawn, so the stated uncertainty is the truth's own: the SE of the three seeds'
    # mean and the beds' own errors (quadrant columns) for a mean of three, in quadrature
    own = np.array([b["bulk_pf_sem"] for b in beds])
    expected = np.hypot(pf.std(ddof=1) / np.sqrt(3), np.sqrt(np.mean(own**2) / 3))
    assert uncertainty == pytest.approx(expected, rel=1e-3)
    assert uncertainty > 0
    # three seeds of one bed, not one bed three times
    assert len(set(np.round(pf, 6))) == 3
