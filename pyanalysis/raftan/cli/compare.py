"""``raftan compare``: two trajectories side by side, with tolerances."""

from __future__ import annotations

import sys

import click

from ..analysis import results_of
from ..compare import Tolerances, compare_results
from ..report import comparison_text
from ._util import echo_notes, force_option, guard_outputs, write_json
from .options import analysis_options, settings_from

_T = Tolerances()


@click.command()
@click.argument("a", type=click.Path(dir_okay=True))
@click.argument("b", type=click.Path(dir_okay=True))
@click.option("--tol-phi", type=click.FloatRange(min=0), default=_T.phi_final,
              show_default=True,
              help="Mean absolute difference of the final phi_theta profiles over the band.")
@click.option("--tol-front", type=click.FloatRange(min=0), default=_T.front, show_default=True,
              help="Largest relative difference of R_L and of R_T after the transient "
                   "(t >= FIT_FROM * t*).")
@click.option("--tol-phi-star", type=click.FloatRange(min=0), default=_T.phi_star,
              show_default=True, help="Absolute difference of phi*.")
@click.option("--tol-t-star", type=click.FloatRange(min=0), default=_T.t_star,
              show_default=True, help="Relative difference of t*.")
@click.option("--tol-n", type=click.FloatRange(min=0), default=_T.n, show_default=True,
              help="Absolute difference of the crack count N.")
@click.option("--tol-alpha", type=click.FloatRange(min=0), default=_T.alpha,
              show_default=True, help="Absolute difference of the mean alpha, degrees.")
@click.option("--json", "json_out", type=click.Path(dir_okay=False, allow_dash=True),
              default=None, show_default="no JSON",
              help="Write the comparison rows as JSON ('-' for stdout, which then gets no "
                   "table).")
@force_option
@analysis_options
def compare(a: str, b: str, tol_phi: float, tol_front: float, tol_phi_star: float,
            tol_t_star: float, tol_n: float, tol_alpha: float, json_out: str | None,
            force: bool, **kwargs) -> None:
    """Analyse trajectories A and B with the same settings (or read an analysis JSON,
    A.json from `raftan analyze --json`, as it was made) and print their results side by
    side with the differences. Exits 0 when every difference is within its tolerance, 1
    when one exceeds it, 2 on bad input. A run that did not jam is compared on what it
    has (the rest n/a, or EXCEEDS against a run that jammed)."""
    settings = settings_from(kwargs)
    if json_out:
        guard_outputs([json_out], inputs=[a, b], force=force, option="--json")
    # Both opened before either is analysed: bad input in B is reported at once, alone.
    results = results_of([a, b], settings)
    for res in results:
        echo_notes(res)
    tol = Tolerances(phi_final=tol_phi, front=tol_front, phi_star=tol_phi_star,
                     t_star=tol_t_star, n=tol_n, alpha=tol_alpha)
    rows = compare_results(results[0], results[1], tol, fit_from=settings.fit_from)
    exceeded = [r["quantity"] for r in rows if r["ok"] is False]
    if json_out:
        write_json({"a": a, "b": b, "rows": rows, "exceeded": exceeded}, json_out)
    if json_out != "-":
        click.echo(comparison_text(rows, a, b))
    if exceeded:
        click.echo(f"raftan: differences exceed tolerance: {', '.join(exceeded)}", err=True)
        sys.exit(1)
