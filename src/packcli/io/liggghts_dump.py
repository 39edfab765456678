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
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import ReadError
from ..fileio import read_regular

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


DEFAULT_CAP = 4 << 30  # bytes of dump text; a run passes the cap its particle count implies


def _read_bytes(path: Path, cap: int) -> bytes:
    def error(message):
        return ReadError(f"{path}: dump file missing" if message == "file not found" else f"{path}: {message}")

    raw = read_regular(path, cap, error=error)
    if raw[:2] == b"\x1f\x8b":
        raw = _inflate(raw, cap, path)
    return raw


def _inflate(raw: bytes, cap: int, path) -> bytes:
    """gunzip (every member), never more than ``cap`` bytes: a gzip bomb is one line, not a
    MemoryError."""
    out, data = [], raw
    size = 0
    while data:
        d = zlib.decompressobj(16 + zlib.MAX_WBITS)
        try:
            chunk = d.decompress(data, cap + 1 - size)
        except zlib.error as exc:
            raise ReadError(f"{path}: truncated or corrupt gzip ({exc})") from None
        size += len(chunk)
        if size > cap or d.unconsumed_tail:
            raise ReadError(f"{path}: inflates past {cap >> 20} MiB, more than this run's particles can fill")
        if not d.eof:
            raise ReadError(f"{path}: truncated or corrupt gzip (ends inside a member)")
        out.append(chunk)
        data = d.unused_data
    return b"".join(out)


def read_dump(path: str | Path, required=("id", "type", "x", "y", "z", "radius"), *, cap: int = DEFAULT_CAP) \
        -> list[Frame]:
    """All frames of a dump file (regular file, at most ``cap`` bytes of text)."""
    path = Path(path)
    raw = _read_bytes(path, cap)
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


def inserted_count(folder: str | Path) -> int:
    """How many particles a packcli deck inserted: its inserted.txt, else the 'PACKCLI inserted N'
    line it printed (stdout.txt, else log.liggghts)."""
    folder = Path(folder)

    def error(message):
        return ReadError(f"{folder}: {message}")

    p = folder / "inserted.txt"
    if p.exists():
        try:
            return int(read_regular(p, 1024, error=error).split()[0])
        except (ValueError, IndexError):
            raise ReadError(f"{p}: not a particle count") from None
    for name in ("stdout.txt", "log.liggghts"):
        p = folder / name
        if p.exists():
            m = re.search(rb"^PACKCLI inserted (\d+)", read_regular(p, 4 << 20, error=error, head=True), re.M)
            if m:
                return int(m.group(1))
    raise ReadError(f"{folder}: no 'PACKCLI inserted' line in stdout.txt or log.liggghts: the particle count "
                    "cannot be checked")


PRINTED_CAP = 256 << 20  # stdout of a run of thousands of taps is a few tens of MB


def printed_lines(folder: str | Path, key: str) -> list[list[str]]:
    """The words after ``PACKCLI <key>`` of every such line a packcli deck printed (stdout.txt,
    else log.liggghts), in order; [] when the run printed none."""
    folder = Path(folder)

    def error(message):
        return ReadError(f"{folder}: {message}")

    pattern = re.compile(rb"^PACKCLI " + re.escape(key.encode()) + rb" ([^\n]*)$", re.M)
    for name in ("stdout.txt", "log.liggghts"):
        p = folder / name
        if p.exists():
            raw = read_regular(p, PRINTED_CAP, error=error)
            return [m.group(1).decode(errors="replace").split() for m in pattern.finditer(raw)]
    raise ReadError(f"{folder}: neither stdout.txt nor log.liggghts: what the deck printed cannot be read")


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
