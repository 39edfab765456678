"""The dump reader against files in every shape it must accept or refuse (pyiron-style scenarios)."""

import gzip

import numpy as np
import pytest

from packcli.errors import ReadError
from packcli.io.liggghts_dump import Frame, read_dump, write_dump

HEADER = "ITEM: TIMESTEP\n{t}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ATOMS id type x y z radius \n"


def _frame(t, n, rng):
    rows = "".join(f"{i + 1} 1 {x:.6g} {y:.6g} {z:.6g} 0.01\n" for i, (x, y, z) in enumerate(rng.random((n, 3))))
    return HEADER.format(t=t, n=n) + rows


@pytest.fixture
def rng():
    return np.random.default_rng(3)


def test_changing_atom_counts(tmp_path, rng):
    # LIGGGHTS inserts and deletes particles: frames of 5, 0 and 12 atoms
    p = tmp_path / "jagged.dump"
    p.write_text(_frame(0, 5, rng) + _frame(100, 0, rng) + _frame(200, 12, rng))
    frames = read_dump(p)
    assert [len(f) for f in frames] == [5, 0, 12]
    assert [f.timestep for f in frames] == [0, 100, 200]
    assert frames[2].col("radius").tolist() == [0.01] * 12


def test_gzip_round_trip(tmp_path, rng):
    data = np.column_stack([np.arange(1, 8), np.ones(7), rng.random((7, 3)), np.full(7, 0.02)])
    fr = Frame(7, np.array([[0, 1], [0, 1], [0, 1]], float), ["id", "type", "x", "y", "z", "radius"], data)
    write_dump(tmp_path / "a.dump.gz", [fr, fr])
    assert gzip.open(tmp_path / "a.dump.gz").read(14) == b"ITEM: TIMESTEP"
    back = read_dump(tmp_path / "a.dump.gz")
    assert len(back) == 2 and np.allclose(back[1].data, data, rtol=1e-8)


@pytest.mark.parametrize("text, msg", [
    (HEADER.format(t=5, n=3) + "1 1 0.1 0.2 0.3 0.01\n2 1 0.1 0.2 0.3 0.01\n", "truncated, 2 of 3"),
    (HEADER.format(t=5, n=2) + "1 1 0.1 0.2 zz 0.01\n2 1 0.1 0.2 0.3 0.01\n", "garbage"),
    (HEADER.format(t=5, n=1).replace(" radius", "") + "1 1 0.1 0.2 0.3\n", "column 'radius' missing"),
    (HEADER.format(t=5, n=1) + "1 1 0.1 0.2 0.3 nan\n", "non-finite"),
    ("ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n", "incomplete"),
    ("hello\n", "not a LIGGGHTS dump"),
    ("", "empty"),
])
def test_bad_dumps_raise_read_error(tmp_path, text, msg):
    p = tmp_path / "bad.dump"
    p.write_text(text)
    with pytest.raises(ReadError, match=msg):
        read_dump(p)


def test_missing_final_frame_of_two(tmp_path, rng):
    good = _frame(0, 4, rng)
    p = tmp_path / "dump_missing_final_step.dump"
    p.write_text(good + HEADER.format(t=100, n=4) + "1 1 0.5 0.5 0.5 0.01\n")
    with pytest.raises(ReadError, match="timestep 100: truncated, 1 of 4"):
        read_dump(p)


def test_truncated_gzip(tmp_path, rng):
    raw = gzip.compress(_frame(0, 50, rng).encode())
    p = tmp_path / "cut.dump.gz"
    p.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ReadError, match="gzip"):
        read_dump(p)


def test_missing_file(tmp_path):
    with pytest.raises(ReadError, match="missing"):
        read_dump(tmp_path / "nope.dump")
