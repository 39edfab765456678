"""The packcli command line. Thin: parse options, call one function of packcli.workflows, print.

Library errors become one line on stderr: ``error: FILE: FIELD: what is wrong``, exit status 2
for bad input and 1 for failed calculations. No traceback reaches the user.
"""

from __future__ import annotations

import functools
import math
import sys

import click

from . import __version__
from .dem import RUN_TIMEOUT_S
from .errors import InputError, PackcliError, one_line


class PackcliClickError(click.ClickException):
    def __init__(self, exc: PackcliError):
        super().__init__(one_line(str(exc)))
        self.exit_code = exc.exit_code

    def show(self, file=None):
        click.echo(f"error: {self.format_message()}", err=True)


class OneLineUsageError(click.ClickException):
    """click's own option errors (a bad --timeout, a missing --model) as one line, like ours."""

    exit_code = 2

    def show(self, file=None):
        click.echo(f"error: {one_line(self.format_message())}", err=True)


class PackcliGroup(click.Group):
    def _one_line(self, call, *args, **kwargs):
        try:
            return call(*args, **kwargs)
        except click.UsageError as exc:
            if type(exc).__name__ == "NoArgsIsHelpError":  # plain `packcli`: the help, as click shows it
                raise
            where = f"{exc.ctx.command_path}: " if exc.ctx is not None else ""
            raise OneLineUsageError(where + exc.format_message()) from None

    def make_context(self, *args, **kwargs):
        return self._one_line(super().make_context, *args, **kwargs)

    def invoke(self, ctx):
        return self._one_line(super().invoke, ctx)


class Seconds(click.ParamType):
    """A wall-clock limit: finite, positive, at most 30 days (nan would switch the limit off)."""

    name = "seconds"

    def convert(self, value, param, ctx):
        try:
            x = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number of seconds", param, ctx)
        if not (math.isfinite(x) and 0 < x <= 30 * 86400):
            self.fail(f"must be a positive number of seconds, at most 30 days (got {value})", param, ctx)
        return x


class Bounds(click.ParamType):
    """LO,HI: two finite numbers, LO < HI (the effect's physical range is checked by the library)."""

    name = "lo,hi"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        items = str(value).split(",")
        try:
            lo, hi = (float(s) for s in items) if len(items) == 2 else (None, None)
        except ValueError:
            lo = hi = None
        if lo is None or not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
            self.fail(f"{value!r} is not LO,HI with LO < HI (two numbers)", param, ctx)
        return (lo, hi)


class CommaList(click.ParamType):
    """Comma-separated names: no empty item, none twice (8:0,8:0 is not two replicates)."""

    name = "list"

    def convert(self, value, param, ctx):
        if isinstance(value, list):
            return value
        items = [s.strip() for s in str(value).split(",")]
        if not any(items) or not all(items):
            self.fail(f"{value!r} has an empty item (give comma-separated names)", param, ctx)
        twice = next((s for i, s in enumerate(items) if s in items[:i]), None)
        if twice is not None:
            self.fail(f"{twice!r} is given twice", param, ctx)
        return items


class PointSeeds(click.ParamType):
    """EXPERIMENT/MIXTURE=N: N seeds at that point (e.g. repose/0:8=8); the names are checked
    against the case by the library."""

    name = "experiment/mixture=n"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        point, _, n = str(value).rpartition("=")
        exp, _, mixture = point.partition("/")
        try:
            seeds = int(n)
        except ValueError:
            seeds = 0
        if not exp or not mixture or not 1 <= seeds <= 100:
            self.fail(f"{value!r} is not EXPERIMENT/MIXTURE=N with N from 1 to 100 (e.g. repose/0:8=8)", param, ctx)
        return (exp, mixture, seeds)


def replicates_options(f):
    """--replicates (seeds per point) and --replicates-at (seeds at named points), given to the
    command as one ``replicates``: a count, None, or a SeedsPerPoint."""
    @functools.wraps(f)
    def wrapper(*args, replicates, replicates_at, **kwargs):
        if replicates_at:  # checked against the case, and for a point named twice, by the library
            from .dem.sweep import SeedsPerPoint

            replicates = SeedsPerPoint(replicates, tuple(replicates_at))
        return f(*args, replicates=replicates, **kwargs)

    wrapper = click.option("--replicates-at", "replicates_at", type=PointSeeds(), multiple=True,
                           help="EXPERIMENT/MIXTURE=N: N seeds at that point instead (repeatable), e.g. a cheap, "
                                "noisy heap: repose/0:8=8.")(wrapper)
    return click.option("--replicates", type=click.IntRange(1, 100), default=None,
                        help="Seeds per point (default: by resolution).")(wrapper)


def timeout_option(f):
    return click.option("--timeout", "timeout_s", type=Seconds(), default=RUN_TIMEOUT_S, show_default=True,
                        help="Wall-clock limit per run, s (a run killed by it is run again only under a longer one).")(f)


def interruptible(f):
    """Ctrl-C and SIGTERM stop a command that runs LIGGGHTS at once: its runs are killed, queued
    ones cancelled, nothing half-done is recorded. Installed explicitly: a process started with
    SIGINT ignored (a background job of a script) would otherwise run on through Ctrl-C."""
    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        import signal

        def stop(signum, frame):
            raise KeyboardInterrupt

        old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            return f(*args, **kwargs)
        finally:
            for s, h in old.items():
                signal.signal(s, h)
    return wrapper


def handle_errors(f):
    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        try:
            return f(*args, **kwargs)
        except PackcliError as exc:
            raise PackcliClickError(exc) from None
    return wrapper


def model_option(f):
    return click.option("--model", "model_name", default="baseline", show_default=True,
                        help="DEM model: CASE/models/NAME.toml (baseline = the case's [dem] table).")(f)


def json_option(f):
    return click.option("--json", "as_json", is_flag=True, help="Print JSON to stdout instead of a table.")(f)


def measurements_option(f):
    return click.option("--measurements", "measurement_files", multiple=True, type=click.Path(dir_okay=False),
                        help="Measurement CSV(s) to use instead of the case's own (repeatable).")(f)


def case_argument(f):
    return click.argument("case", type=click.Path())(f)


def _dump(obj):
    from .fileio import dumps

    click.echo(dumps(obj), nl=False)


@click.group(cls=PackcliGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="packcli")
def main():
    """packcli: compare powder packing measurements (tap/bulk density, angle of repose) with
    packing models, see where they fail, and find the missing physics."""


@main.command()
@case_argument
@json_option
@handle_errors
def check(case, as_json):
    """Validate a case (folder or case.toml) and summarise it."""
    from .workflows import run_check

    c, info = run_check(case)
    if as_json:
        _dump(info)
        return
    click.echo(f"case {c.id}: {c.title}")
    click.echo(f"  powders: {', '.join(c.powders)}; mixtures: {', '.join(c.mixtures)}")
    click.echo(f"  measurements: {info['measurements']} ({', '.join(info['observables'])})")
    click.echo(f"  tabulated models: {', '.join(c.tables) or 'none'}")
    click.echo("ok")


@main.command()
@case_argument
@json_option
@handle_errors
def psd(case, as_json):
    """Particle size distributions: each powder's fit and each mixture's number-weighted radius
    moments (mean radius, polydispersity, skewness) beside the case's tabulated ones."""
    from .workflows import run_psd

    _, prow, mrow = run_psd(case)
    if as_json:
        _dump({"powders": prow, "mixtures": mrow})
        return
    for r in prow:
        click.echo(f"{r['powder']}: {r['psd']}")
        line = f"   D10/D50/D90 {r['d10_um']:.2f}/{r['d50_um']:.2f}/{r['d90_um']:.2f} um (volume)"
        if "fit_max_relative_error" in r:
            line += f"; fit error max {100 * r['fit_max_relative_error']:.1f} % (rms log {r['fit_rms_log_error']:.3f})"
        click.echo(line)
    click.echo("")
    has_table = any("table_polydispersity" in r for r in mrow)
    head = f"{'mixture':<8} {'<R> um':>8} {'delta':>7} {'S':>7} {'n-frac 1st':>10}"
    if has_table:
        head += f"   | table: {'<R> um':>7} {'delta':>6} {'S':>8}"
    click.echo(head)
    for r in mrow:
        line = (f"{r['mixture']:<8} {r['mean_radius_um']:>8.2f} {r['polydispersity']:>7.3f} "
                f"{r['skewness']:>7.3f} {r['number_fraction_first']:>10.3f}")
        if "table_polydispersity" in r:
            line += (f"   |        {r['table_mean_radius_um']:>7.2f} {r['table_polydispersity']:>6.2f} "
                     f"{r['table_skewness']:>8.4f}")
        click.echo(line)
    if has_table:
        click.echo("\nnote: moments computed from the PSDs differ from the tabulated ones where the columns disagree;"
                   "\n      a bimodal mixture by mass is strongly right-skewed in number (S >> 0).")


@main.command("compare")
@case_argument
@click.option("--model", "models", multiple=True, required=True,
              help="Model spec (repeatable): desmond, lpm, cpm, dem (the case's sweep), table:NAME, each with "
                   "its options (desmond:moments=table, cpm:K=9, dem:resolution=quick,model=NAME, any ...,wall_mm=D); "
                   "see the README's model table.")
@measurements_option
@click.option("-o", "--out", "out_dir", type=click.Path(file_okay=False),
              help="Output folder (default: CASE/results/compare-<models>).")
@click.option("--no-plot", is_flag=True, help="Skip the PNG figures.")
@click.option("--no-ledger", is_flag=True, help="Do not append this comparison to the case's error ledger.")
@json_option
@handle_errors
def compare_cmd(case, models, measurement_files, out_dir, no_plot, no_ledger, as_json):
    """Compare models with the measurements: per-point residuals, z-scores, flags and metrics;
    writes points.csv, metrics.json and a figure per observable."""
    from .compare import format_table
    from .outputs import metrics_document
    from .workflows import run_compare

    c, result, written = run_compare(case, list(models), measurement_files=list(measurement_files) or None,
                                     out_dir=out_dir, plot=not no_plot, ledger=not no_ledger)
    if as_json:
        _dump(metrics_document(result, c))
        return
    click.echo(format_table(result), nl=False)
    click.echo(f"wrote {', '.join(str(p) for p in written.values())}")


@main.command()
@case_argument
@click.option("--reference", help="Reference mixture (default: the case's magnetic.reference_mixture).")
@click.option("--target", help="Mixture whose change is checked against the case's claims.")
@click.option("--model", "model_spec", help="Take PF from a model instead of the measured tap_pf.")
@measurements_option
@json_option
@handle_errors
def magnetic(case, reference, target, model_spec, measurement_files, as_json):
    """Magnetic estimate from PF (paper eqs. 4-5: Mr = f Ms, Hc = (1-f) Ms / 2), relative to a
    reference mixture, and a check of the case's claimed changes."""
    from .workflows import run_magnetic

    _, rows, summary = run_magnetic(case, reference=reference, target=target, model_spec=model_spec,
                                    measurement_files=list(measurement_files) or None)
    if as_json:
        _dump({"summary": summary, "mixtures": rows})
        return
    click.echo(f"PF source: {summary['source']}; changes relative to {summary['reference']}")
    click.echo(f"{'mixture':<8} {'PF %':>6} {'Mr/Ms':>6} {'Hc/Ms':>6} {'dMr %':>7} {'dHc %':>7}")
    for r in rows:
        click.echo(f"{r['mixture']:<8} {100 * r['pf']:>6.2f} {r['mr_over_ms']:>6.3f} {r['hc_over_ms']:>6.3f} "
                   f"{r['mr_change_percent']:>+7.1f} {r['hc_change_percent']:>+7.1f}")
    if "coercivity_claim" in summary:
        click.echo(f"{summary['reference']} -> {summary['target']}: coercivity {summary['coercivity_claim']}")
        click.echo(f"{summary['reference']} -> {summary['target']}: magnetisation {summary['magnetisation_claim']}")


@main.command()
@case_argument
@click.option("-o", "--out", "out", type=click.Path(dir_okay=False), help="Figure (default CASE/results/history.png).")
@json_option
@handle_errors
def history(case, out, as_json):
    """The error ledger: every comparison made on the case, oldest first, and a figure of the
    RMSE falling (or not) from model to model."""
    from .workflows import run_history

    c, df, fig = run_history(case, out=out)
    if as_json:
        _dump(df.to_dict(orient="records"))
        return
    if df.empty:
        click.echo(f"{c.id}: the ledger is empty (every packcli compare adds to it)")
        return
    width = max(len("model"), *(len(m) for m in df.model))  # whole names: DEM models differ at the end
    click.echo(f"{'#':>3} {'created':<25} {'model':<{width}} {'observable':<11} {'subset':<11} {'n':>3} {'RMSE':>8}")
    for r in df.itertuples():
        unit = "pt" if r.unit == "percentage points" else r.unit
        click.echo(f"{r.entry:>3} {r.created:<25} {r.model:<{width}} {r.observable:<11} {r.subset:<11} {r.n:>3} "
                   f"{r.rmse:>6.2f} {unit}")
    click.echo(f"wrote {fig}")


@main.command()
@case_argument
@click.option("--model", "models", multiple=True, help="Models to show (default: every model in the ledger).")
@measurements_option
@click.option("-o", "--out", "out", type=click.Path(dir_okay=False), help="HTML file (default CASE/results/report.html).")
@handle_errors
def report(case, models, measurement_files, out):
    """One self-contained HTML page: measured vs every model, the residual map coloured by z, the
    latest diagnosis, the ledger's error plot."""
    from .workflows import run_report

    _, path = run_report(case, out=out, models=list(models) or None, measurement_files=list(measurement_files) or None)
    click.echo(f"wrote {path}")


RESOLUTION = click.Choice(["quick", "default", "fine"])


# ---------------------------------------------------------------- the validation loop
@main.command()
@case_argument
@click.option("--truth", required=True, help="The DEM model that makes the data (CASE/models/NAME.toml).")
@click.option("--noise", "noise", multiple=True, help="1-sigma noise: a number (packing fractions) or observable=number; "
              "default 0.005, repose_deg=1 and flow_coefficient=0.01; hausner_ratio's default is the two PFs' noise carried "
              "into their ratio.")
@click.option("--seed", type=click.IntRange(1, 10**6), default=1, show_default=True)
@click.option("-o", "--out", "out_path", required=True, type=click.Path(dir_okay=False), help="Measurements CSV to write.")
@click.option("--observables", type=CommaList(), default="tap_pf,bulk_pf,repose_deg", show_default=True,
              help="Of tap_pf, bulk_pf, hausner_ratio (two of those three at most), repose_deg and flow_coefficient "
              "(the funnel's discharge, from the heaps' runs).")
@click.option("--mixtures", type=CommaList(), default=None,
              help="Comma-separated (default: all; repose where the case measured it).")
@click.option("--repose-mixtures", type=CommaList(), default=None,
              help="Comma-separated mixtures whose angle of repose is made (default: as --mixtures; the paper "
              "measured the pure powders' heaps only).")
@click.option("--resolution", type=RESOLUTION, default="quick", show_default=True)
@click.option("--replicates", type=click.IntRange(1, 10), default=1, show_default=True,
              help="Truth runs per point; a value is their mean, as a laboratory averages repeats (at most 10: "
                   "--seed N's truth seeds are 1000 + 10 N + 1 ...).")
@click.option("--jobs", type=click.IntRange(1, 256), default=1, show_default=True)
@timeout_option
@interruptible
@handle_errors
def synth(case, truth, noise, seed, out_path, observables, mixtures, repose_mixtures, resolution, replicates, jobs,
          timeout_s):
    """Write measurements made by a 'truth' DEM model plus noise, in the measurement schema: data
    with a hidden effect."""
    from .workflows import run_synth

    _, rows = run_synth(case, truth, out_path, noise_items=noise, seed=seed, observables=observables,
                        mixtures=mixtures, repose_mixtures=repose_mixtures, resolution=resolution, jobs=jobs,
                        timeout_s=timeout_s, replicates=replicates)
    click.echo(f"wrote {out_path}: {len(rows)} observations from truth model {truth}")


@main.command("diagnose")
@case_argument
@model_option
@click.option("--candidates", type=CommaList(), default=None,
              help="Comma-separated effects (default: every effect not in the model).")
@click.option("--resolution", type=RESOLUTION, default="quick", show_default=True)
@click.option("--replicates", type=click.IntRange(1, 100), default=None)
@click.option("--max-replicates", type=click.IntRange(1, 100), default=None,
              help="Replicates the model and a best candidate's probe go up to while its response is resolved on "
                   "none of its evidence points [default: 3].")
@click.option("--jobs", type=click.IntRange(1, 256), default=1, show_default=True)
@measurements_option
@click.option("-o", "--out", "out_dir", type=click.Path(file_okay=False), help="Output folder.")
@timeout_option
@click.option("--dry-run", is_flag=True,
              help="Run nothing: price the model's and every candidate's probe runs (the least the diagnosis costs).")
@json_option
@interruptible
@handle_errors
def diagnose_cmd(case, model_name, candidates, resolution, replicates, max_replicates, jobs, measurement_files, out_dir,
                 timeout_s, dry_run, as_json):
    """Which physical effect is the model missing? Runs each candidate effect at its probe strength
    (cached), fits the residual as a multiple of each response, ranks them; bar chart and JSON."""
    from .loop.diagnose import format_diagnosis, to_document
    from .workflows import run_diagnose, run_dry_diagnose

    if dry_run:
        _, plan = run_dry_diagnose(case, model_name, resolution=resolution, candidates=candidates, jobs=jobs,
                                   replicates=replicates, measurement_files=list(measurement_files) or None,
                                   timeout_s=timeout_s)
        _print_dry_run(plan, as_json)
        if not as_json:
            click.echo("the first queue only: a probe whose response is unresolved runs again with more replicates "
                       "(--max-replicates) and the best candidates at other strengths, as the first queue's numbers decide")
        return
    _, d, out = run_diagnose(case, model_name, resolution=resolution, candidates=candidates, jobs=jobs,
                             replicates=replicates, measurement_files=list(measurement_files) or None,
                             out_dir=out_dir, max_replicates=max_replicates, timeout_s=timeout_s)
    if as_json:
        _dump(to_document(d))
        return
    click.echo(format_diagnosis(d), nl=False)
    click.echo(f"wrote {out}")


@main.command("calibrate")
@case_argument
@model_option
@click.option("--add", "effects", type=CommaList(), required=True,
              help="The effect to add and fit (one parameter each); comma-separated effects are fitted together.")
@click.option("--on", "on", type=CommaList(), required=True,
              help="Comma-separated calibration observables, e.g. repose_deg.")
@click.option("--resolution", type=RESOLUTION, default="quick", show_default=True)
@replicates_options
@click.option("--max-evals", type=click.IntRange(3, 50), default=None,
              help="DEM sweeps for the fit [default: 8 for one effect, 4 per effect + 1 for several].")
@click.option("--bounds", type=Bounds(), default=None,
              help="LO,HI: search the parameter between these (default: probe/30 to 10 x probe, in range).")
@click.option("--jobs", type=click.IntRange(1, 256), default=1, show_default=True)
@measurements_option
@timeout_option
@click.option("--dry-run", is_flag=True,
              help="Run nothing: price the first sweep, the fit's others at its price, and the sweeps before and "
                   "after.")
@json_option
@interruptible
@handle_errors
def calibrate_cmd(case, model_name, effects, on, resolution, replicates, max_evals, bounds, jobs, measurement_files,
                  timeout_s, dry_run, as_json):
    """Fit added effects on chosen observables over real DEM runs (several together: with their
    uncertainties and correlation), write the new model file, and report calibration and
    validation errors apart."""
    from .loop.calibrate import format_calibration
    from .workflows import run_calibrate, run_dry_calibrate

    if as_json and not dry_run:
        raise PackcliClickError(InputError("goes with --dry-run (a calibration prints its report)",
                                           field="--json"))
    if dry_run:
        _, plan = run_dry_calibrate(case, model_name, effects, on, resolution=resolution, jobs=jobs,
                                    max_evals=max_evals, replicates=replicates, bounds=bounds,
                                    measurement_files=list(measurement_files) or None, timeout_s=timeout_s)
        _print_calibration_plan(plan, as_json)
        return
    _, c = run_calibrate(case, model_name, effects, on,
                         resolution=resolution, jobs=jobs, max_evals=max_evals, replicates=replicates,
                         bounds=bounds, measurement_files=list(measurement_files) or None, timeout_s=timeout_s)
    click.echo(format_calibration(c), nl=False)


# ---------------------------------------------------------------- DEM


class Progress:
    """One status line on stderr while LIGGGHTS runs; silent when not a TTY or with --quiet."""

    def __init__(self, quiet: bool, stages: list[str] | None = None, cap_steps: int | None = None):
        self.on = not quiet and sys.stderr.isatty()
        self.stages = stages or []
        self.cap = cap_steps

    def stage(self, run_id, stage, step, ke):
        if not self.on:
            return
        where = f"stage {self.stages.index(stage) + 1}/{len(self.stages)} {stage}" if stage in self.stages else stage
        cap = f"/{self.cap}" if self.cap else ""
        click.echo(f"\r{run_id[:36]:<36} {where:<18} step {step}{cap} KE {ke:.2e} J    ", err=True, nl=False)

    def run_done(self, rendered, st, done, total):
        if self.on:
            click.echo(f"\r[{done}/{total}] {rendered.run_id[:40]:<40} {st.status}{' (cached)' if st.cached else ''}"
                       + " " * 20, err=True)

    def close(self):
        if self.on:
            click.echo("", err=True)


def _status_line(st) -> str:
    line = f"{st.run_id}: {st.status}"
    if st.failure:
        line += f" ({st.failure}: {st.message})"
    elif st.message:
        line += f" ({st.message})"
    if st.cached:
        line += " [cached]"
    return line


@main.command()
@case_argument
@click.option("--experiment", required=True, help="An experiment of dem/experiments: fill, tap or repose.")
@click.option("--mixture", required=True, help="A mixture label of the case, e.g. 5:3.")
@click.option("-o", "--out", "out_dir", required=True, type=click.Path(file_okay=False), help="Run folder to create.")
@click.option("--resolution", type=RESOLUTION, default="default", show_default=True)
@click.option("--seed", type=click.IntRange(1, 10000), default=1, show_default=True)
@click.option("--mpi", type=click.IntRange(1, 64), default=1, show_default=True, help="MPI ranks the deck is split for.")
@model_option
@handle_errors
def render(case, experiment, mixture, out_dir, resolution, seed, mpi, model_name):
    """Render one LIGGGHTS run (deck, meshes, meta.json) into a folder, and print its DEM scaling.
    With --model, the deck that model's sweep runs (the same run id)."""
    from .workflows import run_render

    rendered, out = run_render(case, experiment, mixture, out_dir, resolution=resolution, seed=seed, mpi=mpi,
                               model=model_name)
    for line in rendered.meta["scaling"]:
        click.echo(line)
    click.echo(f"wrote {out} ({', '.join(sorted(rendered.files))})")


@main.command()
@click.argument("folder", type=click.Path(file_okay=False))
@timeout_option
@click.option("--mpi", type=click.IntRange(1, 64), default=None, help="MPI ranks (default: as rendered).")
@click.option("--force", is_flag=True, help="Run again even if the folder holds a finished run.")
@click.option("--allow-edited-deck", is_flag=True,
              help="Run a deck that differs from the one rendered (it must still pass the command check).")
@click.option("--quiet", is_flag=True, help="No progress line.")
@json_option
@interruptible
@handle_errors
def run(folder, timeout_s, mpi, force, allow_edited_deck, quiet, as_json):
    """Run a rendered folder with LIGGGHTS; writes status.json (and result.json). Exit 1 if it failed.
    Only a deck that matches its render-time digest and uses only packcli's own commands runs."""
    from .dem.run_folder import stage_caps, stage_names
    from .workflows import run_folder_meta, run_rendered

    meta = run_folder_meta(folder)
    stages = stage_names(meta)
    # planned steps: the time cap of every stage (the settle gate usually stops far earlier)
    cap = sum(stage_caps(meta)) * meta["chunk_steps"]
    prog = Progress(quiet, stages, cap)
    st = run_rendered(folder, timeout_s=timeout_s, mpi=mpi, force=force, on_progress=prog.stage,
                 allow_edited=allow_edited_deck)
    prog.close()
    if as_json:
        click.echo(st.to_json(), nl=False)
    else:
        click.echo(_status_line(st))
        for k, v in st.result.items():
            if isinstance(v, float):
                click.echo(f"  {k}: {v:.4g}")
    if not st.ok:
        sys.exit(1)


@main.command()
@click.argument("folder", type=click.Path(file_okay=False))
@json_option
@handle_errors
def analyse(folder, as_json):
    """Analyse a run folder's dumps: packing fractions (bulk and core), compaction curve, repose."""
    from .workflows import run_analyse

    meta, res = run_analyse(folder)
    if as_json:
        _dump(res)
        return
    click.echo(f"{meta['experiment']} of {meta['mixture']} ({meta['run_id']})")
    for k, v in res.items():
        if isinstance(v, float):
            click.echo(f"  {k}: {v:.4g}")
        elif isinstance(v, (int, str)):  # counts, flags and what a number is based on
            click.echo(f"  {k}: {v}")


@main.command()
@case_argument
@click.option("--experiments", type=CommaList(), default="tap,repose", show_default=True,
              help="Comma-separated: fill, tap, repose.")
@click.option("--mixtures", type=CommaList(), default=None,
              help="Comma-separated mixture labels (default: all; repose: where measured).")
@click.option("--jobs", type=click.IntRange(1, 256), default=1, show_default=True, help="Runs at once.")
@click.option("--mpi", type=click.IntRange(1, 64), default=1, show_default=True, help="MPI ranks per run.")
@click.option("--resolution", type=RESOLUTION, default="default", show_default=True)
@replicates_options
@click.option("--force", is_flag=True, help="Rerun finished runs.")
@timeout_option
@click.option("--quiet", is_flag=True, help="No progress lines.")
@click.option("--executor", type=click.Choice(["local", "dask"]), default="local", show_default=True,
              help="local: a pool of --jobs runs on this machine; dask: a dask.distributed cluster.")
@click.option("--scheduler", default=None, help="dask scheduler address (tcp://host:8786); none = a local cluster.")
@model_option
@click.option("--dry-run", is_flag=True,
              help="Run nothing: print every run's particles, steps and forecast wall time on this machine.")
@json_option
@interruptible
@handle_errors
def sweep(case, experiments, mixtures, jobs, mpi, resolution, replicates, force, timeout_s, quiet, executor, scheduler,
          model_name, dry_run, as_json):
    """Render, run (cached) and analyse DEM runs over the case's mixtures; writes results.csv that
    `packcli compare CASE --model dem` reads."""
    from .dem.experiments import MEASURED_BY
    from .workflows import run_dry_sweep, run_sweep

    if scheduler and executor != "dask":
        raise PackcliClickError(InputError("--scheduler goes with --executor dask", field="--scheduler"))
    if dry_run:
        _, plan = run_dry_sweep(case, experiments, mixtures, resolution=resolution, replicates=replicates, jobs=jobs,
                                mpi=mpi, force=force, model=model_name, timeout_s=timeout_s)
        _print_dry_run(plan, as_json)
        return
    prog = Progress(quiet)
    c, res = run_sweep(case, experiments, mixtures, resolution=resolution, replicates=replicates, jobs=jobs, mpi=mpi,
                       force=force, timeout_s=timeout_s, on_event=prog.run_done, executor=executor, scheduler=scheduler,
                       model=model_name)
    prog.close()
    if as_json:
        _dump({"folder": str(res.folder), "results": res.results.to_dict(orient="records"),
               "failed": [{"run_id": r.run_id, "failure": r.failure, "message": r.message} for r in res.failed],
               "stages_not_settled": [{"run_id": r.run_id, "stages": r.stages_not_settled, "message": r.message}
                                      for r in res.runs if r.ok and r.stages_not_settled]})
    else:
        click.echo(f"{len(res.runs)} runs ({sum(r.cached for r in res.runs)} cached), {len(res.failed)} failed; "
                   f"results in {res.folder}")
        for r in res.results.itertuples():
            if r.observable in MEASURED_BY:
                sem = "" if r.sem != r.sem else f" ± {r.sem:.4f}"
                own = getattr(r, "within_sem", math.nan)
                own = "" if own != own else f", within-run ± {own:.4f}"
                click.echo(f"  {r.mixture:<6} {r.observable:<14} {r.value:.4f}{sem}  (n={r.n}{own})")
        for r in res.failed:
            click.echo(f"  FAILED {_status_line(r)}")
        for r in res.runs:  # numbers kept, but a stage nobody measured ran to its cap (a tap between dumps)
            if r.ok and r.stages_not_settled:
                click.echo(f"  note {_status_line(r)}")
        from .dem.sweep import convergence_summary, order_summary

        for note in (convergence_summary(res.planned), order_summary(res.runs)):
            if note:
                click.echo(note)
        if res.forecast_wall_s is not None and any(not r.cached for r in res.runs):
            click.echo(f"wall time {_seconds(res.wall_time_s)}, forecast {_seconds(res.forecast_wall_s)} "
                       "(both in the manifest, per run)")
    if res.failed and len(res.failed) == len(res.runs):
        sys.exit(1)


def _seconds(s) -> str:
    if s is None or s != s:
        return "unknown"
    if s < 120:
        return f"{s:.3g} s"
    return f"{s / 60:.3g} min" if s < 7200 else f"{s / 3600:.3g} h"


def _dry_run_document(plan) -> dict:
    from dataclasses import asdict

    p = plan.probe
    return {"folder": str(plan.folder), "jobs": plan.jobs, "probe": asdict(p) if p else None,
            "convergence": plan.convergence, "size_spread": plan.size_spread,
            "probe_error": plan.probe_error, "wall_time_forecast_s": plan.wall_s,
            "wall_time_cap_s": plan.wall_cap_s, "particle_steps": plan.particle_steps,
            "runs": [{**asdict(f), "cached": f.run_id in plan.cached, "timed_out": f.run_id in plan.timed_out,
                      "adopted_from": plan.adopted.get(f.run_id),
                      **({"model": plan.models[f.run_id]} if plan.models else {})} for f in plan.forecasts]}


def _print_calibration_plan(plan, as_json: bool):
    stages = (("first", "the fit's first sweep, on the calibration points", plan.first),
              ("before", "the model itself, on every measured point", plan.before),
              ("validation", "the calibrated model, on the other measured points (at the first sweep's values)",
               plan.validation))
    if as_json:
        _dump({"evaluations": plan.evaluations, "first_values": plan.first_values,
               "evaluation_forecast_s": plan.evaluation_s, "wall_time_forecast_s": plan.wall_s,
               **{key: _dry_run_document(d) for key, _, d in stages}})
        return
    values = ", ".join(f"{k} = {v:.4g}" for k, v in plan.first_values.items())
    for key, title, d in stages:
        click.echo(f"{title}{' (' + values + ')' if key == 'first' else ''}:")
        if d.forecasts:
            _print_dry_run(d, False)
        else:
            click.echo("  none")
    click.echo(f"calibration: up to {plan.evaluations} sweeps for the fit, each priced as the first "
               f"({_seconds(plan.evaluation_s)}; the others' values depend on what it measures, and a value that "
               f"arches a funnel or slows a heap changes its own price), then the two sweeps above: about "
               f"{_seconds(plan.wall_s)} in all on {plan.first.jobs} job(s)")


def _print_dry_run(plan, as_json: bool):
    p = plan.probe
    if as_json:
        _dump(_dry_run_document(plan))
        return
    # a queue of several models (diagnose --dry-run): whose run each is, first
    def whose(f):
        return f"{plan.models[f.run_id][:40]:<40} " if plan.models else ""
    click.echo((f"{'model':<40} " if plan.models else "")
               + f"{'run':<34} {'particles':>9} {'spheres':>9} {'steps':>9} {'cap':>9} {'forecast':>10} {'at most':>10}  basis")
    for f in plan.forecasts:
        done = f.run_id in plan.cached or f.run_id in plan.adopted
        shown = (("timed out" if f.run_id in plan.timed_out else "cached") if f.run_id in plan.cached
                 else "adopted" if done else _seconds(f.wall_s))
        basis = f"the same deck's run of {plan.adopted[f.run_id]}" if f.run_id in plan.adopted else f.basis
        click.echo(f"{whose(f)}{f.run_id[:34]:<34} {f.particles:>9} {f.spheres:>9} {f.steps:>9.3g} {f.steps_cap:>9.3g} "
                   f"{shown:>10} {'' if done else _seconds(f.wall_cap_s):>10}  "
                   f"{basis}")
    killed = (f", {len(plan.timed_out)} of them killed by a --timeout no longer than this one: a longer one runs them "
              "again" if plan.timed_out else "")
    taken = f", {len(plan.adopted)} taken from other models' runs of the same deck" if plan.adopted else ""
    click.echo(f"{len(plan.forecasts)} runs, {len(plan.to_run)} to run ({len(plan.cached)} done{killed}{taken}), "
               f"{plan.particle_steps:.3g} particle-steps "
               f"expected; on {plan.jobs} job(s): {_seconds(plan.wall_s)} expected, at most {_seconds(plan.wall_cap_s)} "
               "(every stage to its time cap)")
    for note in (plan.convergence, plan.size_spread):
        if note:
            click.echo(note)
    if p is None:
        click.echo(f"no wall-time forecast: {plan.probe_error}")
    else:
        click.echo(f"priced at {p.particle_steps_per_s:.3g} particle-steps/s + {p.startup_s:.2g} s start-up per run "
                   f"(probe of {p.measured}{', cached in ' + p.cache_file if p.cached else ''}), "
                   "or at the speed a run's basis names (the case's recorded runs)")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
