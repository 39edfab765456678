"""No number from a broken dump or a failed run: real LIGGGHTS runs of the small case, their dumps
then broken in the ways a disk, a hand or a bug breaks them. packcli analyse prints no number,
says what is wrong in one line, and a run whose dump fails a check is a failure of its own class."""

import gzip
import json
import shutil

import numpy as np
import pytest

from packcli.cli import main
from packcli.io.liggghts_dump import Frame, read_dump, write_dump

pytestmark = pytest.mark.liggghts


@pytest.fixture(scope="module")
def finished(dem_runs):
    """A finished fill run and a finished tap run (real LIGGGHTS, shared across the module)."""
    from pathlib import Path

    out = {}
    for exp in ("fill", "tap"):
        r, st = dem_runs(exp, "1:1")
        assert st.ok, st.message
        out[exp] = Path(st.folder)
    return out


def _copy(src, tmp_path):
    dst = tmp_path / "run"
    shutil.copytree(src, dst)
    return dst


def _edit_frames(path, edit):
    frames = read_dump(path)
    write_dump(path, [Frame(f.timestep, f.box, f.columns, edit(f.data.copy(), f.columns)) for f in frames])


def _col(cols, name):
    return cols.index(name)


def _analyse_fails(runner, folder, expect, code=2):
    res = runner.invoke(main, ["analyse", str(folder)])
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == code, (res.stdout, res.stderr)
    assert len(lines) == 1 and expect in lines[0], res.stderr
    assert res.stdout == "" and "Traceback" not in res.stderr  # no number printed
    return lines[0]


def test_the_unbroken_runs_analyse(runner, finished):
    for exp, folder in finished.items():
        res = runner.invoke(main, ["analyse", str(folder), "--json"])
        assert res.exit_code == 0, res.stderr
        doc = json.loads(res.stdout)
        assert 0.5 < doc["bulk_pf"] < 0.75


@pytest.mark.parametrize("exp, dump, edit, expect", [
    ("fill", "fill.dump", lambda d, c: np.where(np.arange(d.shape[1]) == _col(c, "radius"), -d, d),
     "radius <= 0"),
    ("fill", "fill.dump", lambda d, c: np.vstack([d, d]), "particle ids appear more than once"),
    ("fill", "fill.dump", lambda d, c: np.vstack([d, np.where(np.arange(d.shape[1]) == _col(c, "id"), d + 10**6, d)]),
     "particles, but"),
    ("fill", "fill.dump", lambda d, c: d[:-3], "particles, but"),
    ("fill", "fill.dump", lambda d, c: d[:0], "no particles in the dump"),
    ("fill", "fill.dump", lambda d, c: _set(d, c, 0, "radius", 1.0), "radius the deck did not render"),
    ("fill", "fill.dump", lambda d, c: _shift(d, c, "x", 0.05), "particles outside the container"),
    ("fill", "fill.dump", lambda d, c: _shift(d, c, "z", -0.01), "particles outside the container"),
    ("tap", "taps.dump", lambda d, c: _shift(d, c, "x", 0.05), "particles outside the container"),
    ("tap", "taps.dump", lambda d, c: np.vstack([d, d]), "(tap 1)"),
])
def test_a_broken_dump_gives_no_number(runner, tmp_path, finished, exp, dump, edit, expect):
    folder = _copy(finished[exp], tmp_path)
    _edit_frames(folder / dump, edit)
    _analyse_fails(runner, folder, expect)


def _set(d, c, row, name, value):
    d[row, _col(c, name)] = value
    return d


def _shift(d, c, name, by):
    d[:, _col(c, name)] += by
    return d


def test_a_zero_width_container_gives_no_inf(runner, tmp_path, finished):
    folder = _copy(finished["fill"], tmp_path)
    meta = json.loads((folder / "meta.json").read_text())
    meta["geometry"]["container_radius_m"] = 0.0
    (folder / "meta.json").write_text(json.dumps(meta))
    _analyse_fails(runner, folder, "geometry.container_radius_m: 0 is outside")


@pytest.mark.parametrize("status, failure", [("failed", "exploded"), ("not_settled", None)])
def test_a_run_that_did_not_finish_gives_no_number(runner, tmp_path, finished, status, failure):
    folder = _copy(finished["tap"], tmp_path)
    st = json.loads((folder / "status.json").read_text())
    st.update(status=status, failure=failure, message="kinetic energy nan")
    (folder / "status.json").write_text(json.dumps(st))
    line = _analyse_fails(runner, folder, f"the run ended as {status}", code=1)
    assert (failure or "") in line


def test_a_directory_or_a_fifo_in_place_of_a_dump(runner, tmp_path, finished):
    import os

    folder = _copy(finished["fill"], tmp_path)
    (folder / "fill.dump").unlink()
    (folder / "fill.dump").mkdir()
    _analyse_fails(runner, folder, "fill.dump: is a directory, not a regular file")
    (folder / "fill.dump").rmdir()
    os.mkfifo(folder / "fill.dump")
    _analyse_fails(runner, folder, "fill.dump: is a FIFO, not a regular file")


def test_a_gzip_bomb_is_one_line_not_a_memory_error(runner, tmp_path, finished):
    folder = _copy(finished["fill"], tmp_path)
    # 64 MB of blanks, about 60 kB compressed: far more than a bed of a few hundred particles writes
    (folder / "fill.dump").write_bytes(gzip.compress(b" " * (64 << 20), compresslevel=1))
    _analyse_fails(runner, folder, "inflates past")


def test_a_dump_that_fails_a_check_is_an_unphysical_run(tmp_path, finished):
    from packcli.dem.experiments import read_results
    from packcli.dem.runner import RunStatus, collect

    folder = _copy(finished["fill"], tmp_path)
    meta = json.loads((folder / "meta.json").read_text())
    _edit_frames(folder / "fill.dump", lambda d, c: np.vstack([d, d]))
    (folder / "result.json").unlink()
    st = collect(RunStatus("x", "finished"), folder, meta, read_results)
    assert st.status == "failed" and st.failure == "unphysical" and "more than once" in st.message
    assert st.result == {} and not (folder / "result.json").exists()


def test_a_periodic_centre_just_past_a_side_is_not_outside():
    """Between neighbour-list rebuilds LIGGGHTS leaves an atom up to half the skin beyond a
    periodic side (measured in frictionless runs); only a centre more than a radius past is out."""
    from packcli.analysis.checks import Unphysical, check_inside

    x, y, z, r = [0.0, 1.0004, -0.5], [0.0, 0.2, -1.0003], [0.5, 0.5, 0.5], [0.1, 0.1, 0.1]
    check_inside(x, y, z, r, kind="periodic", half_width=1.0, floor=0.0, top=2.0, where="t")
    with pytest.raises(Unphysical, match="1 particles outside"):
        check_inside(x + [1.3], y + [0.0], z + [0.5], r + [0.1], kind="periodic", half_width=1.0, floor=0.0,
                     top=2.0, where="t")


@pytest.fixture(scope="module")
def heap(dem_runs):
    """A finished heap of the small case (0:1, particle rolling 0.3)."""
    from pathlib import Path

    _, st = dem_runs("repose", "0:1", effects={"rolling_resistance": {"coefficient": 0.3}})
    assert st.ok, (st.failure, st.message)
    return Path(st.folder)


def _heap_outcome(tmp_path, heap, edit):
    from packcli.dem.experiments import read_results
    from packcli.dem.runner import RunStatus, collect

    folder = _copy(heap, tmp_path)
    meta = json.loads((folder / "meta.json").read_text())
    tip = meta["geometry"]["tip_z_m"]

    def on_plate(d, c):
        z = d[:, _col(c, "z")]
        return edit(d, c, z <= tip)

    _edit_frames(folder / "heap.dump", on_plate)
    (folder / "result.json").unlink()
    return collect(RunStatus("x", "finished"), folder, meta, read_results)


def test_a_crater_is_unphysical_and_a_flat_layer_is_no_heap(tmp_path, heap):
    """A pour makes a heap or spreads flat; it never makes a crater that rises to the plate's rim
    (an adhesive heap may rise around the orifice, its outer flank still falling: that flank is
    measured, test_repose_analysis.py). The heap cut to a cone open upward (its surface rising
    outward at the heap's own slope) fails the check; the same particles
    spread as a rippled layer about five diameters deep, whose fitted angle is below zero within
    its sectors' scatter, are no_heap, not `unphysical` (measured before: the test case's 1:0
    heap of rolling 0.1 spread flat, fitted -0.13 deg, and was failed as unphysical)."""
    def crater(d, c, plate):
        x, y, z = (d[:, _col(c, k)] for k in ("x", "y", "z"))
        rho = np.hypot(x, y)
        reach = rho[plate].max()
        keep = ~plate | (z <= z[plate].max() * rho / reach)
        return d[keep]

    st = _heap_outcome(tmp_path / "crater", heap, crater)
    assert (st.status, st.failure) == ("failed", "unphysical") and "angle of repose" in st.message, st.message

    def layer(d, c, plate):
        # spread flat with ripples: the sectors' flanks rise outward in two quadrants and fall in
        # the other two (by 3 and 2.4 diameters over the layer's reach): the sectors' mean angle
        # comes out below zero (-7.1 deg, measured: the check failed it before) and within twice
        # its standard error
        rng = np.random.default_rng(7)
        r = d[plate, _col(c, "radius")]
        n, dia = int(plate.sum()), 2 * r.max()
        reach = 0.9 * np.hypot(d[plate, _col(c, "x")], d[plate, _col(c, "y")]).max()
        rho, phi = reach * np.sqrt(rng.random(n)), 2 * np.pi * rng.random(n)
        rising = (phi // (np.pi / 2)) % 2 == 0
        top = 5 * dia + np.where(rising, 3.0, -2.4) * dia * rho / reach
        d[plate, _col(c, "x")], d[plate, _col(c, "y")] = rho * np.cos(phi), rho * np.sin(phi)
        d[plate, _col(c, "z")] = r + (top - 2 * r) * rng.random(n) ** 0.2  # most near the top
        return d

    st = _heap_outcome(tmp_path / "layer", heap, layer)
    assert (st.status, st.failure) == ("failed", "no_heap"), (st.failure, st.message)


def test_a_heap_grown_up_to_the_funnel_tip_is_the_apparatus_outcome_not_an_angle(tmp_path, heap):
    """The same heap stretched upward until its crest is half a particle under the funnel's tip:
    the tip ended its growth, so no angle comes out (heap_at_funnel); stretched to two particles
    under it, it is a steeper heap with an angle."""
    def stretched(gap_diameters):
        def edit(d, c, plate):
            z, r = d[:, _col(c, "z")], d[:, _col(c, "radius")]
            tip = json.loads((heap / "meta.json").read_text())["geometry"]["tip_z_m"]
            # the one factor that puts the highest particle top exactly at the crest wanted
            crest, up = tip - gap_diameters * 2 * r.max(), plate & (z > 0)
            d[plate, _col(c, "z")] = z[plate] * float(np.min((crest - r[up]) / z[up]))
            return d
        return edit

    st = _heap_outcome(tmp_path / "at_tip", heap, stretched(0.5))
    assert (st.status, st.failure) == ("failed", "heap_at_funnel"), (st.failure, st.message)
    assert "tip_height_diameters" in st.message and st.result["heap_height"] > 0
    below = _heap_outcome(tmp_path / "below_tip", heap, stretched(2.0))
    assert below.status == "finished" and 0 < below.result["repose_deg"] < 90


def test_a_sphere_leaving_the_box_between_rebuilds_is_inside_and_a_run_failed_so_is_read_again(tmp_path, dem_runs):
    """LIGGGHTS removes a sphere whose centre leaves a funnel run's box only at its next
    neighbour-list rebuild, so a dump can hold one falling past the plate's edge just under the
    box's floor (the paper case's S heap under a 16-L-diameter tip lost 27 min so: 2 spheres 3.8 um
    under it). Within its radius it is inside; two radii under, outside. A run the old check failed
    so is read again on the next sweep (the analysis, not LIGGGHTS, decided its failure) and
    gives its heap; a run LIGGGHTS itself failed is not read again."""
    from packcli.dem.experiments import read_results
    from packcli.dem.runner import RunStatus, collect, execute, load_status

    r, st = dem_runs("repose", "0:1", effects={"rolling_resistance": {"coefficient": 0.3}})
    assert st.ok, st.message
    meta = json.loads(r.files["meta.json"])
    g = meta["geometry"]

    def falling(name, depth_radii):
        folder = tmp_path / name / r.run_id
        shutil.copytree(st.folder, folder)

        def edit(d, c):
            x, y, z, rad = (d[:, _col(c, k)] for k in ("x", "y", "z", "radius"))
            i = int(np.argmax(np.where(z < g["tip_z_m"], np.hypot(x, y), -1)))  # the heap's outermost sphere
            d[i, _col(c, "x")], d[i, _col(c, "y")] = g["plate_radius_m"] + rad[i], 0.0
            d[i, _col(c, "z")] = g["box_z_lo_m"] - depth_radii * rad[i]
            return d

        _edit_frames(folder / "heap.dump", edit)
        return folder

    inside = collect(RunStatus("x", "finished"), falling("half", 0.5), meta, read_results)
    assert inside.ok and abs(inside.result["repose_deg"] - st.result["repose_deg"]) < 1.0, inside.message
    out = collect(RunStatus("x", "finished"), falling("two", 2.0), meta, read_results)
    assert (out.status, out.failure) == ("failed", "unphysical") and "outside the container" in out.message

    def recorded(name, failure, version):
        folder = falling(name, 0.5)
        old = load_status(folder)
        old.status, old.failure, old.message, old.result = "failed", failure, "as recorded", {}
        old.analysis_version = version
        (folder / "status.json").write_text(old.to_json())
        (folder / "result.json").unlink()
        return execute(r, folder.parent, timeout_s=600, read_results=read_results), folder

    again, folder = recorded("reread", "unphysical", read_results.version - 1)
    assert again.ok and again.cached and again.failure is None, (again.failure, again.message)
    assert again.result["repose_deg"] == pytest.approx(inside.result["repose_deg"])
    assert load_status(folder).ok and (folder / "result.json").exists()
    crashed, folder = recorded("crashed", "crashed", None)  # LIGGGHTS's own failure: it stands
    assert (crashed.status, crashed.failure) == ("failed", "crashed") and not (folder / "result.json").exists()
