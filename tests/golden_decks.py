"""The golden decks: what packcli renders for the bundled case and the test case, under the
baseline and under every effect at its probe strength, kept byte for byte in
tests/data/golden/. tests/test_golden_decks.py compares; a refactor must change no deck by
accident. Where a deck changes on purpose, regenerate and say why in the commit (cached runs
rerun when their deck changes). A combination the case refuses to render (more particles than its
max_particles) is kept as one line saying so:

    python tests/golden_decks.py --write
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
GOLDEN = HERE / "data" / "golden"
VERSION = "3.8.0"  # the LIGGGHTS version string rendered into the hash (not into the deck text)

# (case folder, mixtures per experiment)
CASES = {
    "dem_case": (HERE / "data" / "dem_case", {"fill": ["1:1"], "tap": ["1:0", "1:1"], "repose": ["1:1"]}),
    "paper": (ROOT / "cases" / "fe-amorphous-bimodal", {"fill": ["5:3"], "tap": ["8:0", "5:3"], "repose": ["8:0", "0:8"]}),
}


def _models(case):
    """(name, settings): the baseline, the case's model files, every effect at its probe."""
    from packcli.dem.models import load_model
    from packcli.effects import EFFECTS

    out = [("baseline", case.dem)]
    models = case.root / "models"
    for p in sorted(models.glob("*.toml")) if models.is_dir() else []:
        out.append((p.stem, load_model(case, p.stem).settings))
    for name, eff in EFFECTS.items():
        values = {p.name: p.probe for p in eff.parameters}
        out.append((f"probe_{name}", eff.apply(case.dem, eff.validate(values))))
    return out


def decks() -> dict[str, bytes]:
    """file name -> deck bytes, for every golden combination."""
    from packcli.case.loader import load_case
    from packcli.dem.render import render
    from packcli.dem.setup import build_setup
    from packcli.errors import InputError

    out = {}
    for label, (folder, plan) in CASES.items():
        case = load_case(folder)
        for model, settings in _models(case):
            for exp, mixtures in plan.items():
                for mix in mixtures:
                    name = f"{label}-{model}-{exp}-{mix.replace(':', '_')}.lmp"
                    try:
                        setup = build_setup(case, mix, exp, resolution="quick", seed=1, settings=settings)
                    except InputError as exc:  # a run the case refuses (its max_particles) is kept as refused
                        out[name] = f"# refused: {exc.field}: {exc.detail}\n".encode()
                        continue
                    out[name] = render(setup, VERSION, model_name=model).files["in.deck"]
        setup = build_setup(case, next(iter(case.mixtures)), "tap", resolution="quick", seed=2, mpi=2)
        out[f"{label}-baseline-tap-mpi2-seed2.lmp"] = render(setup, VERSION).files["in.deck"]
    return out


def main(argv):
    if argv != ["--write"]:
        print(__doc__)
        return 2
    GOLDEN.mkdir(parents=True, exist_ok=True)
    for old in GOLDEN.glob("*.lmp"):
        old.unlink()
    for name, data in decks().items():
        (GOLDEN / name).write_bytes(data)
    print(f"wrote {len(list(GOLDEN.glob('*.lmp')))} decks to {GOLDEN}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
