"""Reader for LIGGGHTS/LAMMPS ``dump custom`` text files (plain or gzip).

Frames may have different atom counts (LIGGGHTS inserts and deletes particles). Each frame's
atom block is parsed in one call to pandas' C parser — no Python loop over lines — so a
million-sphere frame reads in about a second. Anything malformed raises :class:`ReadError` with
the file, the frame's timestep and what is wrong; a reader never returns half a frame.
"""

from __future__ import annotations

import gzip
import io
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import ReadError

_ITEM = re.compile(rb"^ITEM: (TIMESTEP|NUMBER OF ATOMS|BOX BOUNDS|ATOMS)(.*)$", re.M)


@dataclass
class Frame:
    timestep: int
    box: np.ndarray  # 3 x 2 (lo, hi)
    columns: list[str]
    data: np.ndarray  # n x len(columns), float64

    def __len__(self) -> int:
        return self.data.shape[0]

    def col(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(name) from None

    def spheres(self):
        """(x, y, z, r) arrays; requires columns x y z radius."""
        return tuple(self.col(c) for c in ("x", "y", "z", "radius"))


def _read_bytes(path: Path) -> bytes:
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ReadError(f"{path}: dump file missing") from None
    if raw[:2] == b"\x1f\x8b":
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError) as exc:
            raise ReadError(f"{path}: truncated or corrupt gzip ({exc})") from None
    return raw


def read_dump(path: str | Path, required=("id", "type", "x", "y", "z", "radius")) -> list[Frame]:
    """All frames of a dump file."""
    path = Path(path)
    raw = _read_bytes(path)
    if not raw.strip():
        raise ReadError(f"{path}: dump file is empty")
    items = list(_ITEM.finditer(raw))
    if not items or items[0].group(1) != b"TIMESTEP":
        raise ReadError(f"{path}: not a LIGGGHTS dump (no 'ITEM: TIMESTEP' header)")
    frames = []
    i = 0
    while i < len(items):
        names = [m.group(1) for m in items[i:i + 4]]
        if names != [b"TIMESTEP", b"NUMBER OF ATOMS", b"BOX BOUNDS", b"ATOMS"]:
            raise ReadError(f"{path}: frame {len(frames) + 1} is incomplete (items {[n.decode() for n in names]})")
        t_item, n_item, b_item, a_item = items[i:i + 4]
        try:
            timestep = int(raw[t_item.end():n_item.start()].split()[0])
            natoms = int(raw[n_item.end():b_item.start()].split()[0])
            box = np.array(raw[b_item.end():a_item.start()].split(), float).reshape(3, 2)
        except (ValueError, IndexError):
            raise ReadError(f"{path}: frame {len(frames) + 1}: malformed header") from None
        columns = a_item.group(2).decode().split()
        for c in required:
            if c not in columns:
                raise ReadError(f"{path}: timestep {timestep}: column {c!r} missing (have {' '.join(columns)})")
        start = a_item.end() + 1
        end = items[i + 4].start() if i + 4 < len(items) else len(raw)
        block = raw[start:end]
        data = _parse_block(block, natoms, len(columns), path, timestep)
        frames.append(Frame(timestep, box, columns, data))
        i += 4
    return frames


def _parse_block(block: bytes, natoms: int, ncols: int, path, timestep) -> np.ndarray:
    if natoms == 0:
        return np.zeros((0, ncols))
    try:
        df = pd.read_csv(io.BytesIO(block), sep=r"\s+", header=None, engine="c", dtype=np.float64)
    except (ValueError, pd.errors.ParserError) as exc:
        raise ReadError(f"{path}: timestep {timestep}: garbage in the atom rows ({str(exc).splitlines()[0]})") from None
    except pd.errors.EmptyDataError:
        raise ReadError(f"{path}: timestep {timestep}: truncated, 0 of {natoms} atom rows") from None
    if df.shape[0] != natoms:
        raise ReadError(f"{path}: timestep {timestep}: truncated, {df.shape[0]} of {natoms} atom rows")
    if df.shape[1] != ncols:
        raise ReadError(f"{path}: timestep {timestep}: rows have {df.shape[1]} columns, header names {ncols}")
    data = df.to_numpy()
    if not np.isfinite(data).all():
        raise ReadError(f"{path}: timestep {timestep}: non-finite values in the atom rows")
    return data


def read_last_frame(path: str | Path, **kw) -> Frame:
    frames = read_dump(path, **kw)
    return frames[-1]


def write_dump(path: str | Path, frames) -> None:
    """Write frames (timestep, box, columns, data) in the same text format (for tests and tools)."""
    out = io.StringIO()
    for fr in frames:
        out.write(f"ITEM: TIMESTEP\n{fr.timestep}\nITEM: NUMBER OF ATOMS\n{len(fr.data)}\n")
        out.write("ITEM: BOX BOUNDS ff ff ff\n")
        for lo, hi in fr.box:
            out.write(f"{lo:.9g} {hi:.9g}\n")
        out.write("ITEM: ATOMS " + " ".join(fr.columns) + " \n")
        np.savetxt(out, fr.data, fmt="%.9g")
    data = out.getvalue().encode()
    p = Path(path)
    p.write_bytes(gzip.compress(data) if p.suffix == ".gz" else data)
