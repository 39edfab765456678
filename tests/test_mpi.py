"""--mpi: LIGGGHTS's own domain decomposition under mpirun gives the same packing as serial runs,
within replicate noise (the trajectories differ: floating-point sums in another order)."""

import statistics

import pytest

pytestmark = pytest.mark.liggghts


def test_two_ranks_pack_like_one(tmp_path, dem_case, liggghts):
    import shutil

    if shutil.which("mpirun") is None:
        pytest.fail("mpirun missing (Debian: openmpi-bin, a dependency of liggghts)")
    from packcli.dem.experiments import read_results
    from packcli.dem.profile import Profile
    from packcli.dem.render import render
    from packcli.dem.runner import execute
    from packcli.dem.setup import build_setup

    version = Profile.from_env().version()
    serial = []
    for seed in (1, 2, 3):
        r = render(build_setup(dem_case, "1:1", "fill", resolution="quick", seed=seed), version)
        st = execute(r, tmp_path, read_results=read_results, timeout_s=600)
        assert st.ok, st.message
        serial.append(st.result["bulk_pf"])
    r2 = render(build_setup(dem_case, "1:1", "fill", resolution="quick", seed=1, mpi=2), version)
    assert "processors 2 1 1" in r2.files["in.deck"].decode()  # split horizontally: a settling bed
    st2 = execute(r2, tmp_path, read_results=read_results, timeout_s=600)
    assert st2.ok, (st2.failure, st2.message, st2.log_tail[-5:])
    mean, sd = statistics.mean(serial), statistics.stdev(serial)
    assert abs(st2.result["bulk_pf"] - mean) <= max(3 * sd, 0.01)
    assert st2.result["particles"] == pytest.approx(r2.setup.estimated_particles, rel=0.2)
