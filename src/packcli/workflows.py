"""One library function per command: the CLI parses options and calls these; they raise only
packcli's own exceptions. Every input is loaded and checked before any output is written."""

from __future__ import annotations

from pathlib import Path

from .case.loader import load_case
from .compare import compare
from .dem import RUN_TIMEOUT_S
from .errors import InputError
from .magnetic import claim_check, magnetic_table
from .models.desmond import mixture_moments_from_psd
from .models.registry import parse_model
from .outputs import comparison_files, default_compare_dir


def run_compare(case_path, model_specs, *, measurement_files=None, out_dir=None, plot=True, ledger=True):
    """Compare, then write every output or none: the folder's files and the ledger entry are
    checked first (no input file overwritten, no directory in a file's place, a ledger that is
    one), and the files are renamed into place together."""
    from . import ledger as _ledger
    from .fileio import write_all

    if not model_specs:
        raise InputError("give at least one --model", field="--model")
    case = load_case(case_path, measurement_files)
    models = [parse_model(s) for s in model_specs]
    result = compare(case, models)
    out = Path(out_dir) if out_dir else default_compare_dir(case, result.models)
    files = comparison_files(result, case, out, plot=plot)
    case.refuse_overwriting_inputs([p for p, _ in files.values()])
    if ledger:
        _ledger.check(case)
    write_all(dict(files.values()))
    if ledger:
        _ledger.append(case, result, command="compare " + " ".join(f"--model {m}" for m in model_specs),
                       details=_model_details(case, models))
    return case, result, {k: p for k, (p, _) in files.items()}


def _model_details(case, models) -> dict:
    """Effects and parameter values of the DEM models compared (for the ledger)."""
    out = {}
    for m in models:
        if getattr(m, "model", None) and m.name.startswith("dem"):
            from .dem.models import load_model

            try:
                dm = load_model(case, m.model)
                out[m.name] = {"dem_model": dm.name, "effects": dm.effects, "resolution": m.resolution}
            except InputError:
                pass
    return out


def run_check(case_path) -> tuple:
    """A case validated, and the summary packcli check prints."""
    c = load_case(case_path)
    info = {"case": c.id, "title": c.title, "file": str(c.file), "powders": list(c.powders),
            "mixtures": list(c.mixtures), "measurements": int(len(c.measurements)),
            "observables": sorted(c.measurements.observable.unique().tolist()) if len(c.measurements) else [],
            "tabulated_models": list(c.tables), "desmond_constant_sets": list(c.desmond_constants)}
    return c, info


def run_psd(case_path) -> tuple:
    """Each powder's PSD (and its fit) and each mixture's number-weighted radius moments beside
    the case's tabulated ones (the paper's Table 3)."""
    case = load_case(case_path)
    return case, powder_rows(case), mixture_rows(case)


def powder_rows(case):
    rows = []
    for p in case.powders.values():
        row = dict(powder=p.name, psd=p.psd.describe(),
                   d10_um=p.psd.d_value(0.1), d50_um=p.psd.d_value(0.5), d90_um=p.psd.d_value(0.9),
                   number_mean_diameter_um=p.psd.number_moment(1))
        if p.fit is not None:
            row["fit_rms_log_error"] = p.fit.rms_log_error
            row["fit_max_relative_error"] = p.fit.max_relative_error
        rows.append(row)
    return rows


def mixture_rows(case):
    ours = mixture_moments_from_psd(case)
    table = {}
    if case.moments_table is not None:
        table = {r.mixture: r for r in case.moments_table.itertuples()}
    rows = []
    for lab, m in ours.items():
        row = dict(mixture=lab, mean_radius_um=m.mean_radius_um, polydispersity=m.polydispersity,
                   skewness=m.skewness,
                   number_fraction_first=m.number_fractions[0] if m.number_fractions else 1.0)
        t = table.get(lab)
        if t is not None:
            row.update(table_mean_radius_um=t.mean_radius_um, table_polydispersity=t.polydispersity,
                       table_skewness=t.skewness)
        rows.append(row)
    return rows


def run_report(case_path, *, out=None, models=None, measurement_files=None):
    from .report import write_report

    case = load_case(case_path, measurement_files)
    return case, write_report(case, out, models)


def run_history(case_path, *, out=None):
    from . import ledger as _ledger
    from .plots import save

    case = load_case(case_path)
    df = _ledger.read(case)
    fig_path = None
    if len(df):
        fig_path = Path(out) if out else case.results_dir() / "history.png"
        case.refuse_overwriting_inputs([fig_path])
        save(_ledger.history_figure(df, case.id), fig_path)
    return case, df, fig_path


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


# ---------------------------------------------------------------- DEM
def run_render(case_path, experiment, mixture, out_dir, *, resolution="default", seed=1, mpi=1, model="baseline"):
    """Render one run of ``model`` into ``out_dir`` (created; must be empty): the deck its sweep
    would run for that seed."""
    from .dem.profile import Profile
    from .dem.render import render
    from .dem.setup import build_setup
    from .fileio import write_all

    case, m = _case_and_model(case_path, model)
    setup = build_setup(case, mixture, experiment, resolution=resolution, seed=seed, settings=m.settings, mpi=mpi)
    try:
        version = Profile.from_env(mpi).version()
    except Exception:
        version = "unknown"
    rendered = render(setup, version, model_name=m.name)
    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError("exists and is not an empty folder", file=str(out), field="-o")
    write_all({out / name: content for name, content in rendered.files.items()})
    return rendered, out


def run_folder_meta(folder) -> dict:
    from .dem.run_folder import read_meta

    return read_meta(folder)


def run_rendered(folder, *, timeout_s=RUN_TIMEOUT_S, mpi=None, force=False, on_progress=None, allow_edited=False):
    """Run a rendered folder in place; record status.json (and result.json when it finished).

    The deck and meshes must be the ones rendered (their digest), unless ``allow_edited``, and
    the deck must pass the command check either way. What an earlier run wrote is removed
    first, status.json before anything else: a run stopped half-way leaves no status, so it is
    never mistaken for a finished one, and a failed rerun leaves no old result behind."""
    from .dem.experiments import read_results
    from .dem.profile import Profile
    from .dem.run_folder import STATUS_FILE, check_inputs, clear_outputs, read_meta
    from .dem.energy_budget import energy_budget_of_meta
    from .dem.runner import collect, load_status, run_in_folder
    from .fileio import write_text

    folder = Path(folder)
    meta = read_meta(folder)
    old = load_status(folder)
    if old is not None and not force and old.status == "finished":
        old.cached = True
        return old
    check_inputs(folder, meta, allow_edited=allow_edited)
    clear_outputs(folder)
    profile = Profile.from_env(mpi if mpi is not None else meta["mpi"])
    st = run_in_folder(folder, meta["run_id"], profile=profile, timeout_s=timeout_s,
                       budget=energy_budget_of_meta(meta), on_progress=on_progress)
    st = collect(st, folder, meta, read_results)
    write_text(folder / STATUS_FILE, st.to_json())
    return st


def run_analyse(folder):
    """The observables of a finished run folder. A run that did not finish (or was never run)
    gives no numbers; every number read from its dumps passes the physical checks."""
    from .dem.experiments import read_results
    from .dem.run_folder import read_meta
    from .dem.runner import load_status, unsettled_unread
    from .errors import CalculationFailed

    folder = Path(folder)
    meta = read_meta(folder)
    st = load_status(folder)
    if st is None:
        raise CalculationFailed(f"{folder}: no finished run to analyse (no readable status.json: run it with "
                                "packcli run)")
    # recorded as not_settled before the rule that only measured stages must settle: its numbers stand
    if st.status != "finished" and not (st.status == "not_settled" and unsettled_unread(st, meta, read_results)):
        why = f" ({st.failure}: {st.message})" if st.failure else f" ({st.message})" if st.message else ""
        raise CalculationFailed(f"{folder}: the run ended as {st.status}{why}; a run that did not finish gives "
                                "no numbers")
    return meta, read_results(folder, meta)


def _case_and_model(case_path, model: str):
    from .dem.models import load_model

    case = load_case(case_path)
    return case, load_model(case, model)


def run_sweep(case_path, experiments, mixtures=None, *, resolution="default", replicates=None, jobs=1, mpi=1,
              force=False, timeout_s=RUN_TIMEOUT_S, on_event=None, executor="local", scheduler=None, model="baseline"):
    from .dem import sweep

    case, m = _case_and_model(case_path, model)
    return case, sweep.run_sweep(case, experiments, mixtures, resolution=resolution, replicates=replicates, jobs=jobs,
                                 mpi=mpi, force=force, timeout_s=timeout_s, on_event=on_event, executor=executor,
                                 scheduler=scheduler, settings=m.settings, model=m.name)


def run_dry_sweep(case_path, experiments, mixtures=None, *, resolution="default", replicates=None, jobs=1, mpi=1,
                  force=False, model="baseline", timeout_s=RUN_TIMEOUT_S):
    from .dem import sweep

    case, m = _case_and_model(case_path, model)
    return case, sweep.dry_run(case, experiments, mixtures, resolution=resolution, replicates=replicates, jobs=jobs,
                               mpi=mpi, settings=m.settings, model=m.name, force=force, timeout_s=timeout_s)


# ---------------------------------------------------------------- the validation loop
def run_diagnose(case_path, model="baseline", *, resolution="quick", candidates=None, jobs=1, replicates=None,
                 measurement_files=None, out_dir=None, max_replicates=None, timeout_s=RUN_TIMEOUT_S):
    from .fileio import dumps, write_all
    from .loop.diagnose import diagnose, diagnosis_figure, to_document
    from .plots import png_bytes

    case = load_case(case_path, measurement_files)
    out = Path(out_dir) if out_dir else case.results_dir() / f"diagnose-{model}-{resolution}"
    case.refuse_overwriting_inputs([out / "diagnosis.json", out / "diagnosis.png"])
    d = diagnose(case, model, resolution=resolution, candidates=candidates, jobs=jobs, replicates=replicates,
                 timeout_s=timeout_s, **({"max_replicates": max_replicates} if max_replicates else {}))
    write_all({out / "diagnosis.json": dumps(to_document(d)).encode(), out / "diagnosis.png": png_bytes(diagnosis_figure(d))})
    return case, d, out


def run_dry_diagnose(case_path, model="baseline", *, resolution="quick", candidates=None, jobs=1, replicates=None,
                     measurement_files=None, timeout_s=RUN_TIMEOUT_S):
    from .loop.diagnose import diagnose_dry_run

    case = load_case(case_path, measurement_files)
    return case, diagnose_dry_run(case, model, resolution=resolution, candidates=candidates, jobs=jobs,
                                  replicates=replicates, timeout_s=timeout_s)


def run_dry_calibrate(case_path, model, effects, on, *, resolution="quick", jobs=1, max_evals=None, replicates=None,
                      bounds=None, measurement_files=None, timeout_s=RUN_TIMEOUT_S):
    from .loop.calibrate import calibrate_dry_run

    case = load_case(case_path, measurement_files)
    return case, calibrate_dry_run(case, model, effects, on, resolution=resolution, jobs=jobs, bounds=bounds,
                                   max_evals=max_evals, replicates=replicates, timeout_s=timeout_s)


def run_calibrate(case_path, model, effects, on, *, resolution="quick", jobs=1, max_evals=None, replicates=None,
                  bounds=None, measurement_files=None, timeout_s=RUN_TIMEOUT_S):
    from . import ledger as _ledger
    from .loop.calibrate import calibrate

    case = load_case(case_path, measurement_files)
    c = calibrate(case, model, effects, on, resolution=resolution, jobs=jobs, max_evals=max_evals, replicates=replicates,
                  bounds=bounds, timeout_s=timeout_s)
    # the ledger keeps calibration and validation errors apart
    from .compare import compare
    from .models.dem import DemResults

    for subset, obs in (("calibration", set(on)), ("validation", None)):
        meas = case.measurements
        keep = meas.observable.isin(obs) if obs else ~meas.observable.isin(set(on))
        if not keep.any():
            continue
        sub = load_case(case_path, measurement_files)
        sub.measurements = meas[keep]
        try:
            result = compare(sub, [DemResults(resolution=resolution, model=model), DemResults(resolution=resolution, model=c.model)])
        except InputError:
            continue
        _ledger.append(sub, result, command=f"calibrate --add {','.join(c.effects)} --on {','.join(on)}",
                       subset=subset, details={f"dem:model={c.model},resolution={resolution}": {
                           f.effect: {f.parameter: f.value} for f in c.fitted}})
    return case, c


def run_synth(case_path, truth, out_path, **kw):
    from .loop.synth import run_synth as _synth

    return _synth(case_path, truth, out_path, **kw)
