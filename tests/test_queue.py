"""Several models' sweeps as one queue (dem/sweep.py run_queue, issue #14: a diagnosis ran its
candidates' sweeps one after another, each waiting for its slowest run). Real LIGGGHTS runs on
the small test case."""

import numpy as np
import pandas as pd
import pytest

from packcli.dem.sweep import run_queue, run_sweep, sweep_dir
from packcli.effects import EFFECTS

pytestmark = pytest.mark.liggghts


@pytest.fixture
def case(tmp_path, liggghts):
    import shutil

    from conftest import DEM_CASE
    from packcli.case.loader import load_case

    d = tmp_path / "case"
    shutil.copytree(DEM_CASE, d)
    return load_case(d)


def test_one_queue_runs_every_models_decks_once_and_writes_each_models_tables(case):
    s = case.dem
    rolling = EFFECTS["rolling_resistance"].apply(s, {"coefficient": 0.3})
    # psd_tails with one class per powder renders the baseline's decks: run once, adopted by the other
    tails = EFFECTS["psd_tails"].apply(s, {"tail_mass": 0.05})
    mixtures = ["1:0", "1:1", "0:1"]
    q = run_queue(case, [(s, "baseline", ["tap"], mixtures), (rolling, "baseline+rolling", ["tap"], mixtures),
                         (tails, "baseline+tails", ["tap"], mixtures)], resolution="quick", jobs=2)
    assert q.ran == 6  # 9 runs asked for, 3 of them the baseline's decks again
    assert 0 < q.utilisation <= 1.0 and q.busy_s > 0
    base, roll, same = q.sweeps
    assert all(st.ok for sw in q.sweeps for st in sw.runs)
    assert [st.run_id for st in same.runs] == [st.run_id for st in base.runs]
    for model in ("baseline", "baseline+rolling", "baseline+tails"):
        folder = sweep_dir(case, model, "quick")
        assert set(pd.read_csv(folder / "results.csv").mixture) == set(mixtures)
        # a sweep of the model afterwards finds every run done: the queue is the sweep
        again = run_sweep(case, ["tap"], mixtures, resolution="quick", settings={"baseline": s,
                          "baseline+rolling": rolling, "baseline+tails": tails}[model], model=model)
        assert all(st.cached for st in again.runs)
    # the adopted runs are the baseline's, to the number
    b = pd.read_csv(sweep_dir(case, "baseline", "quick") / "results.csv").set_index(["mixture", "observable"])
    t = pd.read_csv(sweep_dir(case, "baseline+tails", "quick") / "results.csv").set_index(["mixture", "observable"])
    assert np.array_equal(b.value.to_numpy(), t.value.reindex(b.index).to_numpy(), equal_nan=True)
    r = pd.read_csv(sweep_dir(case, "baseline+rolling", "quick") / "results.csv").set_index(["mixture", "observable"])
    assert (r.value.reindex(b.index) != b.value).any()  # another model: its own runs
