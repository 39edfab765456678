"""What an experiment is (ASE's calculator template: write the inputs, run the stages, read the
results): its deck template, its geometry in units of the case's apparatus length (the largest
particle of the whole case, so that every mixture of a case meets the same apparatus), its meshes, its
settle stages, the observables its runs yield, how lost atoms are treated, what meta.json must
hold for it, and how its dumps become numbers. One module per experiment (fill.py, tap.py,
repose.py) and one registry line in __init__.py; the core asks the experiment and names none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ...errors import InputError, excerpt
from ...io.liggghts_dump import read_dump

# expected poured packing used only to size the insertion (the result is measured, not assumed)
PF_GUESS = 0.6
ROW_BYTES = 200  # a dump row (id type x y z radius at 9 digits) is under 80 bytes


@dataclass
class Layout:
    """An experiment's geometry and protocol for one run, and what sizing the run needs."""

    geometry: dict
    protocol: dict
    v_max: float  # the highest impact speed (m/s): the Hertz time limit of the time step
    solid_volume: float  # m3 of particles to insert
    fall_time: float  # s: how long the pour takes; the settle cap is at least three times it


@dataclass(frozen=True)
class Experiment:
    name: str
    template: str  # templates/<template>: the deck
    observables: tuple  # what compare can take from its runs
    result_columns: tuple  # what its results table holds per mixture (observables and companions)
    lost_atoms: str = "error"  # thermo_modify lost: a particle leaving the box ends the run, or is removed
    geometry_keys: tuple = field(default_factory=tuple)  # (key, low, high) meta.json must hold

    def layout(self, case, settings, d_max: float, density: float, apparatus: float, finest: float) -> Layout:
        """``apparatus``: the length (m) the experiment's sizes are counted in, one per case;
        ``finest``: the finest D50 among the powders ``apparatus`` is taken over (m, simulated; the
        tap's stroke counts in it);
        ``d_max``: this run's largest particle, for clearances."""
        raise NotImplementedError

    def boundary(self, geometry: dict) -> str:
        return "f f f"

    def within_run_se(self, result: dict) -> dict:
        """result column -> the standard error one run of it carries by itself (a heap's sector
        scatter, a bed's spread over its core blocks, the compaction law's asymptote): the error
        a prediction has even with one replicate (issue #14). Missing or NaN: none known."""
        return {}

    def plate(self, settings) -> dict | None:
        """The per-pair values of a plate surface of its own (property -> value), or None: no plate."""
        return None

    def meshes(self, setup) -> dict[str, bytes]:
        """STL files the deck loads (name -> bytes)."""
        return {}

    def convergence(self, geometry: dict, class_cost: float) -> dict | None:
        """Whether a run's geometry and size classes are converged (what it says with its scaling),
        or None where no benchmark covers the experiment. ``class_cost``: the classes' RCP below
        the whole PSD's (dem/setup.py:class_report)."""
        return None

    def stages(self, protocol: dict) -> list[str]:
        """The settle stages of a run, in the order the deck prints them."""
        raise NotImplementedError

    def settle_ke_ratio(self, settings) -> float:
        """The settle gate: translational KE / (particles x m g d) at which a stage is at rest."""
        return settings.settle_ke_ratio

    def stage_caps(self, protocol: dict, max_chunks: int, chunk_time: float) -> list[int]:
        """Each stage's time cap in settle chunks, in the order of stages(): ``max_chunks`` (the
        run's cap, from the pour) unless a stage's physics has a shorter time of its own."""
        return [int(max_chunks)] * len(self.stages(protocol))

    def stages_measured(self, protocol: dict) -> list[str]:
        """The stages whose state at rest a number is read from. A run is ``not_settled`` only where
        one of these did not come to rest within its cap; another that did not (a tap that the
        next tap goes on from) is recorded in its status, and its numbers stand."""
        return self.stages(protocol)

    def expected_stages(self, protocol: dict) -> list[str]:
        """The stages a run is expected to go through (a deck that stops itself early, as the
        tap's plateau rule does, prints fewer than its caps allow): what the cost prior counts."""
        return self.stages(protocol)

    def default_mixtures(self, case) -> list[str]:
        return list(case.mixtures)

    def check_meta(self, meta: dict, file: str):
        """What meta.json must hold beyond the geometry keys."""

    def read_results(self, folder: Path, meta: dict) -> dict:
        raise NotImplementedError


def dump_cap(meta: dict, frames: int) -> int:
    """Bytes of dump text a run can write: ``frames`` frames of at most four times the particles
    it was sized for (the insertion lands near the estimate)."""
    return frames * ((4 * int(meta["estimated_particles"]) + 1000) * ROW_BYTES + 4096)


def read_frames(folder: Path, meta: dict, name: str, frames: int = 1) -> list:
    return read_dump(Path(folder) / name, cap=dump_cap(meta, frames))


def rendered_radii(meta) -> list[float]:
    """The radii of the spheres the deck simulates (a clump's spheres, or the class's sphere)."""
    return [c.get("atom_radius_m", 0.5 * c["diameter_m"]) for c in meta["classes"]]


def sphere_classes(meta, r):
    """The size class each sphere belongs to (index into meta["classes"]), by its rendered radius
    (the checks have made sure every radius is one of them)."""
    import numpy as np

    radii = np.array(rendered_radii(meta))
    return np.argmin(np.abs(np.asarray(r, float)[:, None] - radii[None, :]), axis=1)


def volume_weights(meta, r):
    """Each sphere's share of its particle's volume: 1 for a sphere, a clump's union volume over
    its spheres' sum for a clump's sphere (the overlaps counted once), by the rendered radius."""
    import numpy as np

    weights = np.array([c.get("volume_weight", 1.0) for c in meta["classes"]])
    if np.all(weights == 1.0):
        return None
    return weights[sphere_classes(meta, r)]


def particle_diameters(meta, r):
    """The diameter of the particle each sphere belongs to (a clump's, not its sphere's)."""
    import numpy as np

    return np.array([c["diameter_m"] for c in meta["classes"]])[sphere_classes(meta, r)]


def insertion_too_small(volume: float, case, settings):
    """LIGGGHTS 3.8 refuses an insertion region under 1e-10 m3 (Region::volume_mc)."""
    if volume < 2e-10:
        raise InputError(f"the insertion region ({volume:.2g} m3) is below LIGGGHTS' floor of 1e-10 m3: raise "
                         f"dem.size_scale (now {settings.size_scale:g})", file=str(case.file), field="dem.size_scale")


def meta_number(d: dict, key: str, lo, hi, whole: bool, *, file, field: str):
    """A number meta.json must hold, in lo..hi (a whole number where ``whole``)."""
    where = f"{field}.{key}" if field else key
    if key not in d:
        raise InputError("missing", file=file, field=where)
    x = d[key]
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        raise InputError(f"must be a finite number (got {excerpt(x) if isinstance(x, str) else type(x).__name__})",
                         file=file, field=where)
    if not lo <= x <= hi:
        raise InputError(f"{x:g} is outside {lo:g}..{hi:g}", file=file, field=where)
    if whole and x != int(x):
        raise InputError(f"must be a whole number (got {x:g})", file=file, field=where)
    return x
