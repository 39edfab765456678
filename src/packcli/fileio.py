"""Files in and out.

* In: every input (a case file, a table, a model file, meta.json, a dump) is read through
  :func:`read_regular`: regular files only, opened without blocking (a FIFO or a device never
  hangs a command), and never more than a stated cap (``/dev/zero`` or a gzip bomb never fills
  memory). Text may start with a UTF-8 byte-order mark (what Excel writes).
* Out: atomic writes, so a reader (or a killed process) never sees half a file; several outputs
  of one command are written all or none (:func:`write_all`). A path that cannot be written is
  one :class:`OutputError` naming it.
"""

from __future__ import annotations

import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .errors import InputError

# size caps of the inputs (bytes); each is far above what a real input of its kind holds
CONFIG_CAP = 1 << 20  # case.toml, a model file, meta.json, status.json: a few kB each
TABLE_CAP = 16 << 20  # a measurement, model or PSD table: a few hundred rows


class OutputError(InputError):
    """An output path that cannot be written: a directory, a read-only mount, /proc."""


def read_regular(path: str | Path, cap: int, *, error=None, head: bool = False) -> bytes:
    """The bytes of a regular file of at most ``cap`` bytes (``head``: its first ``cap`` bytes,
    however long it is).

    ``error(message)`` makes the exception to raise (default: :class:`InputError` naming the
    file). The file is opened with O_NONBLOCK, so opening a FIFO returns at once, and checked
    with fstat on the open descriptor (no race between the check and the read)."""
    p = Path(path)

    def fail(message):
        raise (error(message) if error else InputError(message, file=str(p))) from None

    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        fail("file not found")
    except OSError as exc:
        fail(f"cannot be opened ({exc.strerror or exc.__class__.__name__})")
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            kind = "a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode) else \
                "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket or special file"
            fail(f"is {kind}, not a regular file")
        chunks, size = [], 0
        while True:
            try:
                b = os.read(fd, min(1 << 20, cap + 1 - size))
            except OSError as exc:
                fail(f"cannot be read ({exc.strerror or exc.__class__.__name__})")
            if not b:
                break
            chunks.append(b)
            size += len(b)
            if head and size >= cap:
                return b"".join(chunks)[:cap]
            if size > cap:
                fail(f"is larger than {_size(cap)}, more than any input of its kind holds")
        return b"".join(chunks)
    finally:
        os.close(fd)


def _size(n: int) -> str:
    return f"{n >> 20} MiB" if n >= 1 << 20 else f"{n >> 10} KiB" if n >= 1 << 10 else f"{n} bytes"


def decode_text(raw: bytes, path: str | Path, *, error=None) -> str:
    """UTF-8 text, with or without a byte-order mark."""
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        message = "is not UTF-8 text"
        raise (error(message) if error else InputError(message, file=str(path))) from None


def read_text(path: str | Path, cap: int = CONFIG_CAP, *, error=None) -> str:
    return decode_text(read_regular(path, cap, error=error), path, error=error)


def _cannot_write(path, exc: OSError) -> OutputError:
    return OutputError(f"cannot be written ({exc.strerror or exc.__class__.__name__})", file=str(path))


def _temporary_beside(path: Path) -> Path:
    if path.is_dir():
        raise OutputError("is a directory, not a file", file=str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent)
    os.close(fd)
    return Path(tmp)


def _publish(tmp: Path, path: Path):
    # mkstemp makes the file 0600; a result file gets the permissions of any file written here
    os.chmod(tmp, 0o666 & ~_UMASK)
    os.replace(tmp, path)


@contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path in the target's folder; rename it over ``path`` on success."""
    path = Path(path)
    tmp = None
    try:
        tmp = _temporary_beside(path)
        yield tmp
        _publish(tmp, path)
    except OSError as exc:
        raise _cannot_write(path, exc) from None
    finally:
        if tmp is not None and tmp.exists():
            tmp.unlink()


def write_all(files: dict) -> list[Path]:
    """Write several outputs all or none: each goes to a temporary beside its target first, and
    only when every one is written are they renamed into place."""
    staged: list[tuple[Path, Path]] = []
    current = None
    try:
        for path, data in files.items():
            current = Path(path)
            tmp = _temporary_beside(current)
            staged.append((tmp, current))
            tmp.write_bytes(data)
        for tmp, path in staged:
            current = path
            _publish(tmp, path)
    except OSError as exc:
        raise _cannot_write(current, exc) from None
    finally:
        for tmp, _ in staged:
            if tmp.exists():
                tmp.unlink()
    return [p for _, p in staged]


def _read_umask() -> int:
    # read once, at import: os.umask can only be read by setting it, which is not safe while
    # the sweep's threads create files
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _read_umask()


def write_text(path: str | Path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def to_jsonable(obj):
    """NaN and infinities become null (JSON has no NaN); numpy scalars become Python numbers."""
    import math

    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        try:
            obj = obj.item()
        except (ValueError, TypeError):
            pass
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps(obj) -> str:
    import json

    return json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n"
