"""``raftan eos``: the equation of state of raftbox's equation-of-state runs."""

from __future__ import annotations

import click

from ..eos import eos_curve, summary
from ..io import open_trajectory
from ._util import fail, force_option, guard_outputs, write_json


@click.command()
@click.argument("trajectories", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--json", "json_out", type=click.Path(dir_okay=False, allow_dash=True),
              default=None, show_default="no JSON",
              help="Write the results (one object per run, under 'runs') to this file ('-' "
                   "for stdout, which then gets no table).")
@click.option("--plot", "plot_out", type=click.Path(dir_okay=False), default=None,
              show_default="no figure", help="Draw P(phi) of every run into this PNG.")
@click.option("--p-jam", type=click.FloatRange(min=0, min_open=True), default=5.0,
              help="phi_J is where the wall's pressure first exceeds this (k/d).")
@click.option("--fit", "p_fit", type=click.FloatRange(min=0, min_open=True), nargs=2,
              default=(0.05, 2.0), help="Pressure range (k/d) of the fit P = A (phi - phi_fit)^2.")
@force_option
def eos(trajectories: tuple[str, ...], json_out: str | None, plot_out: str | None,
        p_jam: float, p_fit: tuple[float, float], force: bool) -> None:
    """The equation of state of each TRAJECTORY, a raftbox run with eos.wall_speed > 0 and
    run.stress: P(phi) from the wall's force and from the interior's virial, phi_J (where
    the pressure first exceeds --p-jam), phi at a set of pressures, and the fit
    P = A (phi - phi_fit)^2 (docs/mechanics.md).

    Exits 2 with a one-line message on bad input (a file that is no such run among them).
    """
    if p_fit[0] >= p_fit[1]:
        fail(f"--fit {p_fit[0]:g} {p_fit[1]:g}: the range is empty (expected low < high)")
    for option, out in (("--json", json_out), ("--plot", plot_out)):
        if out:
            guard_outputs([out], inputs=list(trajectories), force=force, option=option)
    docs, curves = [], []
    for path in trajectories:
        with open_trajectory(path) as traj:
            curve = eos_curve(traj)
        curves.append(curve)
        docs.append(summary(curve, p_jam=p_jam, p_fit=p_fit))
    if json_out != "-":
        click.echo(f"{'run':<40} {'A (k)':>6} {'v_w':>8} {'phi_J':>7} {'phi(0.1)':>9} "
                   f"{'phi(1)':>7} {'fit A':>8} {'phi_fit':>8} {'in/wall':>8}")
        for d in docs:
            p, f = d["parameters"], d["fit"]
            click.echo(f"{d['file'][-40:]:<40} {p['attraction']:>6g} {p['wall_speed']:>8.2g} "
                       f"{d['phi_J']:>7.4f} {d['phi_at']['0.1']:>9.4f} {d['phi_at']['1']:>7.4f} "
                       f"{f['A'] or float('nan'):>8.3g} {f['phi_fit'] or float('nan'):>8.4f} "
                       f"{d['interior_over_wall_jammed'] or float('nan'):>8.3f}")
    if json_out:
        write_json({"runs": docs, "p_jam": p_jam}, json_out)
    if plot_out:
        from ..eos_plots import plot_curves
        try:
            plot_curves(curves, docs, plot_out)
        except OSError as exc:
            fail(f"{plot_out}: cannot write ({exc.strerror or exc})")
        click.echo(plot_out)
