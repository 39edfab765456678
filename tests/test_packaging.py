"""The wheel users install holds every module of src/ and every deck template (a hand-kept
package list once left packcli.loop and packcli.effects out; .ci/wheel-smoke also installs the
wheel in a fresh venv and runs a real sweep from it)."""

import subprocess
import sys
import zipfile

import pytest

from conftest import ROOT


def test_wheel_holds_every_module_and_template(tmp_path):
    res = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(tmp_path), str(ROOT)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    (wheel,) = tmp_path.glob("packcli-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {"packcli/" + p.relative_to(ROOT / "src" / "packcli").as_posix()
               for p in (ROOT / "src" / "packcli").rglob("*.py")}
    templates = {"packcli/templates/" + p.relative_to(ROOT / "templates").as_posix()
                 for p in (ROOT / "templates").rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    data = {"packcli/" + p.relative_to(ROOT / "src" / "packcli").as_posix()
            for p in (ROOT / "src" / "packcli").rglob("*.toml")}  # the speed probe's case (dem/cost.py)
    assert modules and templates and data
    assert modules - names == set()
    assert templates - names == set()
    assert data - names == set()


def test_nothing_a_run_writes_is_committed():
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    if not files:
        pytest.skip("not a git checkout")
    written = [f for f in files if f.endswith((".dump", "log.liggghts", "status.json", "stdout.txt"))]
    assert written == []
