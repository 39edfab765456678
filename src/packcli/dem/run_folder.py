"""A rendered run folder read back: ``meta.json`` validated like any input (a folder is data a
user may have been sent), the deck and meshes checked against the digest recorded when they were
rendered, and the files a run writes, which are cleared before it runs again."""

from __future__ import annotations

import json
import re
from pathlib import Path

from ..case import validate as v
from ..errors import InputError, excerpt
from ..fileio import CONFIG_CAP, read_regular, read_text
from .deck_check import FILE_NAME, check_deck
from .experiments import EXPERIMENTS
from .experiments.base import meta_number
from .render import content_digest

META_FILE = "meta.json"
STATUS_FILE = "status.json"
RESULT_FILE = "result.json"
PID_FILE = "liggghts.pid"
# what a run writes into its folder (and nothing else is ever deleted from a folder)
OUTPUT_FILES = (STATUS_FILE, RESULT_FILE, "fill.dump", "taps.dump", "heap.dump", "inserted.txt", "stdout.txt",
                "log.liggghts", PID_FILE)
INPUT_CAP = 64 << 20  # a deck of 10,000 taps is about 9 MB
_HEX64 = re.compile(r"^[0-9a-f]{64}$")
_RUN_ID = re.compile(r"^[a-z0-9][a-z0-9._+-]{0,159}$")

# (key, low, high, whole number) of the numbers packcli reads from meta.json
_NUMBERS = (("seed", 1, 1e6, True), ("mpi", 1, 64, True), ("estimated_particles", 1, 5e6, True),
            ("mean_particle_mass", 1e-30, 1e3, False), ("chunk_steps", 1, 1e9, True), ("max_chunks", 1, 1e8, True))


def read_meta(folder) -> dict:
    """meta.json of a run folder, every value packcli uses from it checked (type and range)."""
    folder = Path(folder)
    p = folder / META_FILE
    if not (p.exists() or p.is_symlink()):
        raise InputError("not a rendered run folder (no meta.json; see packcli render)", file=str(folder))
    try:
        meta = json.loads(read_text(p, CONFIG_CAP))
    except (ValueError, RecursionError):
        raise InputError("is not valid JSON", file=str(p)) from None
    check_meta(meta, str(p))
    return meta


def _string(d: dict, key: str, pattern, *, file, field=""):
    x = d.get(key)
    if not isinstance(x, str) or not pattern.fullmatch(x):
        raise InputError(f"missing or not a {key} packcli writes", file=file, field=key if not field else f"{field}.{key}")
    return x


def check_meta(meta, file: str):
    if not isinstance(meta, dict):
        raise InputError("must be a JSON object (the run's metadata)", file=file)
    name = meta.get("experiment")
    if name not in EXPERIMENTS:
        raise InputError(f"unknown experiment {excerpt(str(name))} (known: {', '.join(EXPERIMENTS)})", file=file,
                         field="experiment")
    exp = EXPERIMENTS[name]
    _string(meta, "mixture", v.LABEL_RE, file=file)
    _string(meta, "run_id", _RUN_ID, file=file)
    _string(meta, "digest", _HEX64, file=file)
    if not isinstance(meta.get("liggghts_version"), str) or len(meta["liggghts_version"]) > 200:
        raise InputError("missing or not a version string", file=file, field="liggghts_version")
    for key, lo, hi, whole in _NUMBERS:
        meta_number(meta, key, lo, hi, whole, file=file, field="")
    classes = meta.get("classes")
    if not isinstance(classes, list) or not 1 <= len(classes) <= 256 or not all(isinstance(c, dict) for c in classes):
        raise InputError("must be a list of 1-256 particle classes", file=file, field="classes")
    for i, c in enumerate(classes):
        meta_number(c, "diameter_m", 1e-12, 10.0, False, file=file, field=f"classes[{i}]")
        meta_number(c, "mass_fraction", 0.0, 1.0, False, file=file, field=f"classes[{i}]")
        for key, lo, hi in (("atom_radius_m", 1e-12, 5.0), ("volume_weight", 1e-3, 1.0)):
            if key in c:
                meta_number(c, key, lo, hi, False, file=file, field=f"classes[{i}]")
    for key in ("geometry", "protocol"):
        if not isinstance(meta.get(key), dict):
            raise InputError("must be a JSON object", file=file, field=key)
    for key, lo, hi in exp.geometry_keys:
        meta_number(meta["geometry"], key, lo, hi, False, file=file, field="geometry")
    exp.check_meta(meta, file)
    inputs = meta.get("inputs", ["in.deck"])
    if not isinstance(inputs, list) or "in.deck" not in inputs or \
            not all(isinstance(n, str) and FILE_NAME.fullmatch(n) for n in inputs) or META_FILE in inputs:
        raise InputError("must list the run's input files by plain name, in.deck among them", file=file,
                         field="inputs")


def stage_names(meta: dict) -> list[str]:
    """The settle stages of a run, in the order the deck prints them."""
    return EXPERIMENTS[meta["experiment"]].stages(meta["protocol"])


def stage_caps(meta: dict) -> list[int]:
    """Each settle stage's cap in chunks, as the deck was rendered with (Experiment.stage_caps)."""
    return EXPERIMENTS[meta["experiment"]].stage_caps(meta["protocol"], int(meta["max_chunks"]),
                                                      int(meta["chunk_steps"]) * float(meta["dt"]))


class EditedDeck(InputError):
    """The deck or a mesh is not what packcli rendered."""


def check_inputs(folder, meta: dict, *, allow_edited: bool = False):
    """Before a run: the deck and meshes hash to the digest recorded at render time (unless
    ``allow_edited``), and the deck passes the command check (always: the digest is no
    signature, anyone who can edit the deck can recompute it)."""
    folder = Path(folder)
    names = meta.get("inputs") or ["in.deck", *sorted(p.name for p in folder.glob("*.stl"))]
    files = {n: read_regular(folder / n, INPUT_CAP) for n in names}
    if not allow_edited and content_digest(files, meta["liggghts_version"]) != meta["digest"]:
        raise EditedDeck(f"the deck or meshes ({', '.join(names)}) differ from what packcli rendered (digest "
                         f"{meta['digest'][:12]}): refusing to run an edited deck; --allow-edited-deck runs it "
                         "after the command check", file=str(folder))
    try:
        text = files["in.deck"].decode("ascii")
    except UnicodeDecodeError:
        raise InputError("holds bytes that are not ASCII (packcli's decks are ASCII)", file=str(folder / "in.deck")) \
            from None
    check_deck(text, file=str(folder / "in.deck"))


def clear_outputs(folder):
    """Remove what an earlier run wrote (the status first, so that a run stopped half-way is
    never taken for the finished one it replaces). Only packcli's own output names are touched."""
    folder = Path(folder)
    for name in OUTPUT_FILES:
        p = folder / name
        if p.is_dir() and not p.is_symlink():
            raise InputError(f"is a directory where a run writes its {name}: move it away", file=str(p))
        try:
            p.unlink(missing_ok=True)
        except OSError as exc:
            raise InputError(f"cannot be removed before the run ({exc.strerror})", file=str(p)) from None
