from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAPER_CASE = ROOT / "cases" / "fe-amorphous-bimodal"
DATA = Path(__file__).resolve().parent / "data"


def _tree(root: Path) -> dict:
    """Every file of a case with its size and mtime, but the DEM run cache (results/dem: a sweep
    of the user's own may be filling it while the tests run)."""
    files = (p for p in root.rglob("*") if p.is_file() and p.relative_to(root).parts[:2] != ("results", "dem"))
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns) for p in files}


@pytest.fixture(scope="session", autouse=True)
def bundled_cases_untouched():
    """The suite leaves the checkout's cases as it found them: a compare on the bundled case once
    appended to its error ledger (results/ledger.sqlite), so the user's `packcli history` listed
    the tests' comparisons. Tests that write copy the case or pass --no-ledger."""
    roots = [PAPER_CASE, DATA / "dem_case"]
    before = [_tree(r) for r in roots]
    yield
    for root, old in zip(roots, before):
        new = _tree(root)
        changed = sorted(k for k in old.keys() | new.keys() if old.get(k) != new.get(k))
        assert not changed, f"the tests wrote into {root}: {changed[:5]}"


@pytest.fixture(scope="session", autouse=True)
def probe_cache(tmp_path_factory):
    """The speed probe's cache (packcli/dem/cost.py) of this test session: probed once, and never
    in the user's own cache."""
    import os

    os.environ["PACKCLI_CACHE_DIR"] = str(tmp_path_factory.mktemp("packcli-cache"))
    return Path(os.environ["PACKCLI_CACHE_DIR"])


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

DEM_CASE = DATA / "dem_case"


def _need_liggghts():
    import os
    import shutil

    if shutil.which(os.environ.get("PACKCLI_LIGGGHTS", "liggghts")) is None:
        if os.environ.get("CI"):
            pytest.fail("LIGGGHTS is not installed: CI must run the real DEM tests (apt-get install liggghts)")
        pytest.skip("LIGGGHTS not installed")


@pytest.fixture(scope="session")
def liggghts():
    _need_liggghts()
    return True


def dem_case_copy(dst: Path, edits: dict) -> Path:
    """A copy of the small DEM case at ``dst`` with each ``old: new`` line of its case.toml
    replaced, each old text found exactly once (so a test fails loudly when the case changes)."""
    import shutil

    shutil.copytree(DEM_CASE, dst)
    text = (dst / "case.toml").read_text()
    for old, new in edits.items():
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    (dst / "case.toml").write_text(text)
    return dst


@pytest.fixture(scope="session")
def shared_twin_case(tmp_path_factory, liggghts):
    """One copy of the small DEM case for every twin test (tests/test_twins.py,
    tests/test_independent_twins.py): each module writes its truth model files into its models/,
    and the model's and its probes' runs, cached in its results, are run once for all of them.

    Its heaps are poured on a plate of 24 diameters, not the case's 16: a heap of a few hundred
    spheres lies at half the angle of a larger one and scatters three times as much
    (benchmarks/heap_size.py, docs/results/heap-plate-size.csv: 16.0 +- 6.2 deg at 16 diameters,
    31.8 +- 3.7 at 24, 31.5 +- 1.9 at 32), so at 16 a twin's heaps measure their own smallness.
    And its funnel's tip is 16 diameters over the plate, not the case's 8: a heap of 24 diameters
    at 35 deg stands 8 high, so the twins' cohesive heaps grew up to an 8-diameter tip (a crest of
    6.4 mm under 6.0) and the tip, not the powder, ended them (heap_at_funnel)."""
    d = dem_case_copy(tmp_path_factory.mktemp("twins") / "case",
                      {"plate_diameters = 16.0": "plate_diameters = 24.0",
                       "tip_height_diameters = 8.0": "tip_height_diameters = 16.0"})
    (d / "models").mkdir()
    return d


@pytest.fixture(scope="session")
def dem_case():
    from packcli.case.loader import load_case

    return load_case(DEM_CASE)


@pytest.fixture(scope="session")
def dem_runs(tmp_path_factory, liggghts, dem_case):
    """Real LIGGGHTS runs shared by the DEM tests: run once per session, on demand."""
    import dataclasses

    from packcli.dem.experiments import read_results
    from packcli.dem.profile import Profile
    from packcli.dem.render import render
    from packcli.dem.runner import execute
    from packcli.dem.setup import build_setup

    base = tmp_path_factory.mktemp("dem_runs")
    version = Profile.from_env().version()
    cache = {}

    def get(experiment, mixture, *, effects=None, seed=1, **settings):
        """A run of the test case with ``effects`` ({name: values}) added and ``settings`` replaced."""
        from packcli.effects import EFFECTS

        effects = effects or {}
        key = (experiment, mixture, seed, tuple((n, tuple(sorted(v.items()))) for n, v in sorted(effects.items())),
               tuple(sorted(settings.items())))
        if key not in cache:
            s = dem_case.dem
            for name, values in effects.items():
                s = EFFECTS[name].apply(s, EFFECTS[name].validate(values))
            if settings:
                s = dataclasses.replace(s, **settings)
            setup = build_setup(dem_case, mixture, experiment, resolution="quick", seed=seed, settings=s)
            r = render(setup, version)
            cache[key] = (r, execute(r, base, timeout_s=600, read_results=read_results))
        return cache[key]

    def many(requests, jobs=2):
        """Several runs, ``requests`` = [(experiment, mixture, {keyword arguments of get})], the
        ones not yet cached run ``jobs`` at a time (each is one LIGGGHTS process): a test that
        needs eight seeds waits for four runs' time, not eight."""
        from concurrent.futures import ThreadPoolExecutor

        def fetch(r):
            return get(r[0], r[1], **r[2])

        # a request listed twice runs once: the first of each in the pool, the rest from the cache
        seen = set()
        firsts = [r for r in requests if not (repr(r) in seen or seen.add(repr(r)))]
        with ThreadPoolExecutor(jobs) as pool:
            list(pool.map(fetch, firsts))
        return [fetch(r) for r in requests]

    get.base = base
    get.many = many
    return get


def one_line_error(exit_code, stderr, code=2):
    """A command failed as packcli fails: exit ``code``, one line ``error: ...``, no traceback."""
    lines = stderr.strip().splitlines()
    assert exit_code == code, (exit_code, stderr)
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in stderr, stderr
    return lines[0]


def liggghts_pids_in(folder):
    """Processes whose working directory lies in ``folder`` (a run's LIGGGHTS and its children)."""
    import os

    pids = []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                if str(folder) in os.readlink(f"/proc/{pid}/cwd"):
                    pids.append(int(pid))
            except OSError:
                pass
    return pids


def render_paper_run(runner, out, experiment, mixture):
    """``packcli render`` of one run of the paper case at the quick resolution: (its output, meta.json)."""
    import json

    from packcli.cli import main

    res = runner.invoke(main, ["render", str(PAPER_CASE), "--experiment", experiment, "--mixture", mixture,
                               "--resolution", "quick", "-o", str(out)])
    assert res.exit_code == 0, res.output
    return res.output, json.loads((out / "meta.json").read_text())


@pytest.fixture
def stand_in_runs(monkeypatch):
    """diagnose with its runs replaced by arithmetic: the one queue it starts with runs nothing."""
    from packcli.loop import diagnose as diag_mod

    monkeypatch.setattr(diag_mod, "prefetch", lambda *a, **k: None)
    return monkeypatch
