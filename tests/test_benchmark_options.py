"""The benchmarks' options are checked before anything runs: a bad --contact, --effects or
--mixtures is one usage line and exit status 2, as argparse's own errors are, not a traceback
after the first deck renders (the benchmark scripts as a user runs them; nothing is simulated)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "cases" / "fe-amorphous-bimodal")
S_BED = "8 cls D0.5-D99.5 friction 0.2 tap"


def run(script, *args):
    return subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *args], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("script,args,says", [
    ("heap_size.py", ["--case", PAPER, "--mixtures", "8:0", "--contact", "restitution=1.5"],
     "--contact: restitution: must be <= 0.99 (got 1.5)"),
    ("heap_size.py", ["--case", PAPER, "--mixtures", "8:0", "--contact", "colour=red"],
     "--contact: colour: unknown key 'colour'"),
    ("heap_size.py", ["--case", PAPER, "--mixtures", "8:0", "--contact", "restitution"],
     "--contact 'restitution': KEY=VALUE"),
    ("heap_size.py", ["--case", PAPER, "--mixtures", "8:0", "--contact", "rolling_model=xyz"],
     "--contact: rolling_model: must be one of cdt, epsd2 (got 'xyz')"),
    # EEPA needs epsd2 rolling: refused as a model file combining them is
    ("heap_size.py", ["--case", PAPER, "--mixtures", "8:0", "--contact", "rolling_model=cdt",
                      "--effects", '{"adhesion_eepa": {"surface_energy": 1e-3}}'],
     "--effects: adhesion_eepa needs rolling epsd2, the case chose rolling cdt"),
    ("heap_size.py", ["--case", PAPER, "--mixtures", "9:0"], "--mixtures: 9:0 not of the case (8:0, 7:1"),
    ("s_bed_ceiling.py", ["--variants", S_BED, "--contact", "friction=0.3"],
     "--contact friction: set by this benchmark's variants"),
    ("s_bed_ceiling.py", ["--variants", "8 cls D0.5-D99.5 frictionless pour", "--contact", "restitution=0.8"],
     "the frictionless pours take none"),
])
def test_bad_benchmark_option_is_one_usage_line(script, args, says):
    r = run(script, *args)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith(f"{script}: error: ") and says in last, last


def test_seed_scatter_refuses_effects_its_case_cannot_combine(tmp_path):
    # a case that chose cdt rolling cannot take EEPA (epsd2): one usage line before anything runs
    import shutil

    from conftest import DEM_CASE

    case = tmp_path / "case"
    shutil.copytree(DEM_CASE, case)
    toml = case / "case.toml"
    toml.write_text(toml.read_text().replace("[dem.contact]\n", '[dem.contact]\nrolling_model = "cdt"\n', 1))
    r = run("seed_scatter.py", "--case", str(case), "--work", str(tmp_path / "work"),
            "--effects", '{"adhesion_eepa": {"surface_energy": 1e-3}}')
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "--effects: adhesion_eepa needs rolling epsd2, the case chose rolling cdt" in r.stderr.strip().splitlines()[-1]
    assert not (tmp_path / "work").exists()


@pytest.mark.liggghts
def test_calibration_evals_reads_a_hand_swept_model_beside_the_calibration(tmp_path, liggghts):
    # a model file that is the base with the effect at one value: its real runs are read with
    # that value; a model that changes anything else is refused (its runs are no evaluation)
    import shutil

    import pandas as pd
    from click.testing import CliRunner
    from conftest import DEM_CASE

    from packcli.cli import main

    case = tmp_path / "case"
    shutil.copytree(DEM_CASE, case)
    (case / "models").mkdir()
    (case / "models" / "coh.toml").write_text('[model]\n[effects.cohesion]\ncohesion_energy_density = 2e4\n')
    (case / "models" / "coh_roll.toml").write_text('[model]\n[effects.cohesion]\ncohesion_energy_density = 2e4\n'
                                                   '[effects.rolling_resistance]\ncoefficient = 0.1\n')
    swept = CliRunner().invoke(main, ["sweep", str(case), "--model", "coh", "--experiments", "fill", "--mixtures",
                                      "1:0", "--resolution", "quick", "--replicates", "2", "--quiet"])
    assert swept.exit_code == 0, swept.output
    csv = tmp_path / "evals.csv"
    res = run("calibration_evals.py", "--case", str(case), "--effect", "cohesion", "--also", "coh", "--csv", str(csv))
    assert res.returncode == 0, res.stderr
    rows = pd.read_csv(csv)
    assert sorted(rows.seed) == [1, 2] and (rows.value == 2e4).all() and (rows.source == "model coh").all()
    assert (rows.status == "finished").all() and rows.result.between(0.3, 0.74).all()  # poured PFs
    res = run("calibration_evals.py", "--case", str(case), "--effect", "cohesion", "--also", "coh_roll")
    assert res.returncode != 0 and "coh_roll is not baseline with cohesion added" in res.stderr
