"""Render a run to plain data: the files to create (deck, STL meshes, metadata) and the content
hash that names the run folder. Jinja2 with StrictUndefined (a missing value is an error, never
empty text) and a ``finalize`` that lets only finite numbers and allow-listed tokens into a deck:
LIGGGHTS has a ``shell`` command, so no free string may ever reach it.
"""

from __future__ import annotations

import functools
import hashlib
import math
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import jinja2
import markupsafe

from .. import __version__
from ..case.validate import slug
from ..constants import GRAVITY
from ..errors import PackcliError
from ..fileio import dumps
from ..effects import Pair
from .experiments import EXPERIMENTS
from .setup import RunSetup

# tokens our own code renders: model keywords, file names, identifiers (no spaces, quotes, ;, $, newlines)
_TOKEN = re.compile(r"^[A-Za-z0-9_.:/+-]+( [A-Za-z0-9_.:/+-]+)*$")
# LIGGGHTS random seeds must be primes > 10000, and no two fixes of a deck may share one
# (measured: a template and the distribution on the same prime abort the run). Templates take
# the first primes above 15,000,000; the distribution and insertion seeds take primes from a
# range of their own, two per replicate seed.


@functools.lru_cache(maxsize=None)
def _prime(n: int, start: int = 15_000_000) -> int:
    """The n-th prime above ``start`` (n = 0, 1, ...)."""
    found, k = -1, start
    while True:
        k += 1
        if k % 2 and all(k % d for d in range(3, int(k**0.5) + 1, 2)):
            found += 1
            if found == n:
                return k


class DeckRenderError(PackcliError):
    """A value that may not go into a deck reached the renderer (a packcli bug, not user input)."""


def _finalize(value):
    if isinstance(value, jinja2.Undefined):
        str(value)  # StrictUndefined raises here: a missing value never renders as empty text
    if isinstance(value, markupsafe.Markup):
        return value  # the output of one of our own macros, whose values were finalized already
    if isinstance(value, bool):
        raise DeckRenderError(f"boolean {value!r} rendered into a deck")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise DeckRenderError(f"non-finite number {value!r} rendered into a deck")
        return f"{value:.10g}"
    if isinstance(value, str):
        if value and not _TOKEN.match(value):
            raise DeckRenderError(f"string {value!r} is not an allow-listed deck token")
        return value
    raise DeckRenderError(f"{type(value).__name__} rendered into a deck")


def templates_dir() -> Path:
    return Path(str(resources.files("packcli.templates")))


def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(templates_dir())),
        undefined=jinja2.StrictUndefined,
        finalize=_finalize,
        # autoescape only so that macro output arrives as Markup (trusted template text); no value
        # that passes _finalize contains a character HTML escaping would change
        autoescape=True,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def _clump_types(classes) -> list:
    """LIGGGHTS' multisphere type of each class (consecutive from 1 over the clumps; None: a sphere)."""
    out, k = [], 0
    for c in classes:
        k += bool(c.spheres)
        out.append(k if c.spheres else None)
    return out


def content_digest(files: dict[str, bytes], liggghts_version: str) -> str:
    """sha256 of a run's input files (deck, meshes) and the LIGGGHTS version: names the run
    folder, and lets ``packcli run`` tell an edited deck from the one rendered."""
    h = hashlib.sha256()
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name] + b"\0")
    h.update(liggghts_version.encode())
    return h.hexdigest()


@dataclass
class RenderedRun:
    """A run as plain data: file name -> content, plus the metadata and the hash of both."""

    setup: RunSetup
    files: dict[str, bytes]
    meta: dict
    run_id: str = ""
    digest: str = ""


def _pair_matrix(n_types: int, wall_type: int, plate_type: int):
    """The n_types x n_types matrix of a per-pair property: a Pair, or (pp, pw) numbers. A plate
    type (0: none) meets the Pair's plate value."""
    def pair_matrix(pp, pw: float | None = None):
        # the context holds a Pair as a dict (RunSetup.as_context), a fragment may pass two numbers
        pair = pp if isinstance(pp, Pair) else Pair(**pp) if isinstance(pp, dict) else Pair(pp, pw)
        vals = []
        for i in range(1, n_types + 1):
            for j in range(1, n_types + 1):
                if plate_type and plate_type in (i, j):
                    vals.append(pair.plate)
                elif wall_type in (i, j):
                    vals.append(pair.pw)
                else:
                    vals.append(pair.pp)
        return vals
    return pair_matrix


def render(setup: RunSetup, liggghts_version: str, model_name: str = "baseline") -> RenderedRun:
    exp = EXPERIMENTS[setup.experiment]
    ctx = setup.as_context()
    ctx.update(
        g=setup.geometry, p=setup.protocol, contact=setup.contact,
        mixture_slug=slug(setup.mixture), packcli_version=__version__,
        skin=0.5 * setup.d_min, thermo_every=setup.chunk_steps,
        check_fraction_r=min(0.5, 1.2 * setup.timestep["fraction_of_rayleigh"] + 0.01),
        check_fraction_h=min(0.5, 1.2 * setup.timestep["fraction_of_hertz"] + 0.01),
        lost=exp.lost_atoms, boundary=setup.geometry["boundary"], gravity=GRAVITY,
        pair_matrix=_pair_matrix(setup.n_types, setup.wall_type, setup.plate_type),
        primes=[_prime(i) for i in range(len(setup.classes))],
        seed_dist=_prime(2 * setup.seed, start=50_000_000), seed_ins=_prime(2 * setup.seed + 1, start=50_000_000),
        insert_fraction=setup.insert_volume_fraction,
        clumps=any(c.spheres for c in setup.classes), clump_types=_clump_types(setup.classes),
        sphere_types=sorted({c.atom_type for c in setup.classes if not c.spheres}),
        total_mass_fraction=sum(c.mass_fraction for c in setup.classes),
        ke_gate_per_particle=setup.settle_ke_ratio * setup.mean_particle_mass * GRAVITY * setup.mean_diameter,
    )
    files: dict[str, bytes] = dict(exp.meshes(setup))
    ctx["mesh_files"] = sorted(files)
    try:
        deck = environment().get_template(exp.template).render(**ctx)
    except jinja2.UndefinedError as exc:
        raise DeckRenderError(f"template {exp.template}: {exc}") from None
    files["in.deck"] = deck.encode()
    meta = {
        "experiment": setup.experiment, "mixture": setup.mixture, "resolution": setup.resolution,
        "seed": setup.seed, "model": model_name, "effects": setup.effects, "contact_line": setup.contact_line,
        "liggghts_version": liggghts_version, "packcli_version": __version__,
        "classes": [dict(powder=c.powder, atom_type=c.atom_type, diameter_m=c.diameter_m,
                         mass_fraction=c.mass_fraction, atom_radius_m=c.atom_radius_m, spheres=len(c.spheres) or 1,
                         volume_weight=c.volume_weight) for c in setup.classes],
        "contact": setup.contact, "dt": setup.dt, "timestep": setup.timestep, "geometry": setup.geometry,
        "protocol": setup.protocol, "estimated_particles": setup.estimated_particles,
        "chunk_steps": setup.chunk_steps, "max_chunks": setup.max_chunks, "mpi": setup.mpi,
        "mean_particle_mass": setup.mean_particle_mass, "settle_ke_ratio": setup.settle_ke_ratio,
        "size_classes": setup.class_rcp, "convergence": setup.convergence, "scaling": setup.scaling_lines(),
    }
    digest = content_digest(files, liggghts_version)
    run_id = f"{setup.experiment}-{slug(setup.mixture)}-s{setup.seed}-{digest[:12]}"
    meta["run_id"], meta["digest"], meta["inputs"] = run_id, digest, sorted(files)
    files["meta.json"] = dumps(meta).encode()
    return RenderedRun(setup, files, meta, run_id, digest)
