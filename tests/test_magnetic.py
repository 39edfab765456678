import pytest

from packcli.magnetic import MagneticChange, coercivity_ratio, magnetisation_ratio
from packcli.workflows import run_magnetic

from conftest import PAPER_CASE


def test_full_density_limits():
    assert magnetisation_ratio(1.0) == 1.0
    assert coercivity_ratio(1.0) == 0.0


def test_paper_coercivity_claim_reproduced():
    # abstract: 60.99 % -> 73.86 % lowers the coercivity term by 32.5 %
    ch = MagneticChange("0:8", "5:3", 0.6099, 0.7386)
    assert ch.coercivity_change_percent == pytest.approx(-32.5, abs=1.0)
    # ... but eq. (4) gives Mr up by 0.7386/0.6099 - 1 = 21.1 %, not the 17.8 % claimed
    assert ch.magnetisation_change_percent == pytest.approx(21.1, abs=0.1)


def test_run_magnetic_on_paper_case():
    _, rows, summary = run_magnetic(PAPER_CASE)
    assert summary["reference"] == "0:8" and summary["target"] == "5:3"
    assert "consistent" in summary["coercivity_claim"]
    assert "NOT match" in summary["magnetisation_claim"]
    ref = next(r for r in rows if r["mixture"] == "0:8")
    assert ref["hc_change_percent"] == 0.0
