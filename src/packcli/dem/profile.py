"""How LIGGGHTS is invoked here: the command (``PACKCLI_LIGGGHTS``, default ``liggghts``, split
with shlex, run without a shell), MPI, and the binary's version (part of every run's hash).

Measured facts that shape this (shared/liggghts-notes.md): ``-screen none`` segfaults in
``fix insert/pack`` and ``fix mesh/surface``, so stdout is captured to a file instead; mpirun
refuses root without OpenMPI's allow-run-as-root variables.
"""

from __future__ import annotations

import functools
import os
import re
import shlex
import shutil
import subprocess
from dataclasses import dataclass, field

from ..errors import SetupError


@dataclass
class Profile:
    command: list[str]
    mpi: int = 1
    mpirun: list[str] = field(default_factory=lambda: ["mpirun"])

    @classmethod
    def from_env(cls, mpi: int = 1) -> "Profile":
        cmd = shlex.split(os.environ.get("PACKCLI_LIGGGHTS", "liggghts"))
        if not cmd:
            raise SetupError("PACKCLI_LIGGGHTS is empty")
        return cls(cmd, int(mpi), shlex.split(os.environ.get("PACKCLI_MPIRUN", "mpirun")))

    def binary(self) -> str:
        path = shutil.which(self.command[0])
        if path is None:
            raise SetupError(f"LIGGGHTS binary {self.command[0]!r} not found on PATH "
                             f"(Debian: apt-get install -y liggghts; or set PACKCLI_LIGGGHTS)")
        return path

    def argv(self, deck: str = "in.deck", log: str = "log.liggghts") -> list[str]:
        base = [self.binary(), *self.command[1:], "-in", deck, "-echo", "none", "-log", log]
        if self.mpi > 1:
            mpirun = shutil.which(self.mpirun[0])
            if mpirun is None:
                raise SetupError(f"--mpi {self.mpi} needs {self.mpirun[0]!r} (Debian: openmpi-bin)")
            return [mpirun, *self.mpirun[1:], "-np", str(self.mpi), *base]
        return base

    def env(self) -> dict:
        env = dict(os.environ)
        if self.mpi > 1:
            env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
            env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        return env

    def version(self) -> str:
        return _version(self.binary())


@functools.lru_cache(maxsize=8)
def _version(binary: str) -> str:
    import tempfile

    # in a scratch folder: LIGGGHTS writes log.liggghts into the working directory even for -h
    try:
        with tempfile.TemporaryDirectory(prefix="packcli-version-") as scratch:
            out = subprocess.run([binary, "-log", "none", "-h"], capture_output=True, text=True, timeout=30,
                                 cwd=scratch).stdout
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise SetupError(f"cannot run {binary} -h: {exc}") from None
    m = re.search(r"LIGGGHTS \(Version ([^,)]+)", out)
    return m.group(1).strip() if m else "unknown"
