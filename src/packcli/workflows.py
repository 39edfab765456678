"""One library function per command: the CLI parses options and calls these; they raise only
packcli's own exceptions. Every input is loaded and checked before any output is written."""

from __future__ import annotations

from pathlib import Path

from .case.loader import load_case
from .compare import compare
from .errors import InputError
from .magnetic import claim_check, magnetic_table
from .models.registry import parse_model
from .outputs import default_compare_dir, write_comparison


def run_compare(case_path, model_specs, *, measurement_files=None, out_dir=None, plot=True):
    if not model_specs:
        raise InputError("give at least one --model", field="--model")
    case = load_case(case_path, measurement_files)
    models = [parse_model(s) for s in model_specs]
    result = compare(case, models)
    out = Path(out_dir) if out_dir else default_compare_dir(case, result.models)
    written = write_comparison(result, case, out, plot=plot)
    return case, result, written


def run_magnetic(case_path, *, reference=None, target=None, model_spec=None, measurement_files=None):
    """PF -> magnetic estimate per mixture, relative to a reference mixture; checks the case's
    claims for reference -> target."""
    case = load_case(case_path, measurement_files)
    reference = reference or case.magnetic.get("reference_mixture")
    target = target or case.magnetic.get("target_mixture")
    for opt, lab in (("--reference", reference), ("--target", target)):
        if lab is not None and lab not in case.mixtures:
            raise InputError(f"{lab!r} is not a mixture of the case ({', '.join(case.mixtures)})", field=opt)
    if model_spec:
        pred = parse_model(model_spec).predict(case)
        pf = {r.mixture: r.value for r in pred[pred.observable == "tap_pf"].itertuples()}
        source = model_spec
    else:
        m = case.measurements[case.measurements.observable == "tap_pf"]
        pf = {r.mixture: r.value for r in m.itertuples()}
        source = "measured tap_pf"
    pf = {lab: pf[lab] for lab in case.mixtures if lab in pf}
    if not pf:
        raise InputError("no tap_pf values to work from", field="--model" if model_spec else "measurements")
    if reference is None:
        reference = next(iter(pf))
    if reference not in pf:
        raise InputError(f"no tap_pf for the reference mixture {reference!r}", field="--reference")
    rows = magnetic_table(pf, reference)
    summary = {"source": source, "reference": reference, "target": target}
    if target is not None and target in pf:
        t = next(r for r in rows if r["mixture"] == target)
        summary.update(
            coercivity_change_percent=t["hc_change_percent"],
            magnetisation_change_percent=t["mr_change_percent"],
            coercivity_claim=claim_check(case.magnetic.get("claimed_coercivity_change_percent"),
                                         t["hc_change_percent"]),
            magnetisation_claim=claim_check(case.magnetic.get("claimed_magnetisation_change_percent"),
                                            t["mr_change_percent"]),
        )
    return case, rows, summary
