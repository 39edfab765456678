"""The packcli command line. Thin: parse options, call one function of packcli.workflows, print.

Library errors become one line on stderr: ``error: FILE: FIELD: what is wrong``, exit status 2
for bad input and 1 for failed calculations. No traceback reaches the user.
"""

from __future__ import annotations

import functools
import json
import sys

import click

from . import __version__
from .errors import PackcliError, one_line


class PackcliClickError(click.ClickException):
    def __init__(self, exc: PackcliError):
        super().__init__(one_line(str(exc)))
        self.exit_code = exc.exit_code

    def show(self, file=None):
        click.echo(f"error: {self.format_message()}", err=True)


def handle_errors(f):
    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        try:
            return f(*args, **kwargs)
        except PackcliError as exc:
            raise PackcliClickError(exc) from None
    return wrapper


def json_option(f):
    return click.option("--json", "as_json", is_flag=True, help="Print JSON to stdout instead of a table.")(f)


def measurements_option(f):
    return click.option("--measurements", "measurement_files", multiple=True, type=click.Path(dir_okay=False),
                        help="Measurement CSV(s) to use instead of the case's own (repeatable).")(f)


def case_argument(f):
    return click.argument("case", type=click.Path())(f)


def _dump(obj):
    click.echo(json.dumps(obj, indent=2, default=float))


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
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
    from .case.loader import load_case

    c = load_case(case)
    info = {"case": c.id, "title": c.title, "file": str(c.file), "powders": list(c.powders),
            "mixtures": list(c.mixtures), "measurements": int(len(c.measurements)),
            "observables": sorted(c.measurements.observable.unique().tolist()) if len(c.measurements) else [],
            "tabulated_models": list(c.tables), "desmond_constant_sets": list(c.desmond_constants)}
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
    from .case.loader import load_case
    from .particles.report import mixture_rows, powder_rows

    c = load_case(case)
    prow, mrow = powder_rows(c), mixture_rows(c)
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
              help="Model spec (repeatable): desmond, desmond:moments=table, desmond:constants=dw2014, "
                   "table:NAME.")
@measurements_option
@click.option("-o", "--out", "out_dir", type=click.Path(file_okay=False),
              help="Output folder (default: CASE/results/compare-<models>).")
@click.option("--no-plot", is_flag=True, help="Skip the PNG figures.")
@json_option
@handle_errors
def compare_cmd(case, models, measurement_files, out_dir, no_plot, as_json):
    """Compare models with the measurements: per-point residuals, z-scores, flags and metrics;
    writes points.csv, metrics.json and a figure per observable."""
    from .compare import format_table
    from .outputs import metrics_document
    from .workflows import run_compare

    c, result, written = run_compare(case, list(models), measurement_files=list(measurement_files) or None,
                                     out_dir=out_dir, plot=not no_plot)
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
