from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAPER_CASE = ROOT / "cases" / "fe-amorphous-bimodal"
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def paper_case():
    from packcli.case.loader import load_case

    return load_case(PAPER_CASE)


@pytest.fixture
def runner():
    from click.testing import CliRunner

    try:
        return CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 keeps stderr apart by default
        return CliRunner()
