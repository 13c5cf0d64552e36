"""``raftan plot``: the figures of one run."""

from __future__ import annotations

import os

import click

from ..analysis import Analysis, results_of
from ..io import open_trajectory
from ..plots import ALL_FIGURES, FORMATS, plot_run
from ._util import echo_notes, fail, force_option, guard_outputs
from .options import analysis_options, settings_from


@click.command()
@click.argument("trajectory", type=click.Path(dir_okay=True))
@click.option("-o", "--output", "outdir", required=True, type=click.Path(),
              help="Folder for the figures (created if missing); an existing figure of "
                   "the same name is replaced only with --force.")
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="png", show_default=True,
              help="png (300 dpi), pdf or svg (vector; the snapshots are embedded images).")
@force_option
@analysis_options
def plot(trajectory: str, outdir: str, fmt: str, force: bool, **kwargs) -> None:
    """Analyse TRAJECTORY (as `raftan analyze`, with the same options), or read its
    analysis JSON (TRAJECTORY.json from `raftan analyze --json`, with the settings it was
    made with; the disks and profiles drawn from the trajectory it names), and write its
    figures to OUTDIR: profiles (phi_theta/phi* against r over time), fronts (R_L, R_T, W,
    R_s against t with the power-law fits), snapshots (the raft at t* and at the last frame
    with its cracks and faces), alpha (histogram of the crack face angles) and summary (one
    page with all of them and the key numbers), and for a run.stress file stress (the band's
    pressure profiles, its force balance and hoop stress against t, the disks coloured by
    their pressure at t*).

    Exits 2 with a one-line message on bad input, an unwritable folder or a figure that
    exists (without --force); for a run that did not jam it draws what could be measured.
    """
    settings = settings_from(kwargs)
    if os.path.exists(outdir) and not os.path.isdir(outdir):
        fail(f"{outdir}: exists and is not a folder")
    guard_outputs([os.path.join(outdir, f"{name}.{fmt}") for name in ALL_FIGURES],
                  inputs=[trajectory], force=force)
    try:
        os.makedirs(outdir, exist_ok=True)
    except OSError as exc:
        fail(f"{outdir}: cannot create the folder ({exc.strerror or exc})")
    if not os.access(outdir, os.W_OK):
        fail(f"{outdir}: folder is not writable")
    (res,) = results_of([trajectory], settings)
    # From an analysis JSON, the figures' disks and every frame's profile come from the
    # trajectory it names; every measured value from the JSON.
    with open_trajectory(res.path) as traj:
        if res.stored is not None:
            Analysis(res.settings).complete(res, traj, ("profiles",))
        try:
            paths = plot_run(res, traj, outdir, fmt)
        except OSError as exc:
            fail(f"{outdir}: cannot write ({exc.strerror or exc})")
    echo_notes(res)
    for name in ALL_FIGURES:
        if name in paths:
            click.echo(paths[name])
