"""``raftan export``: a trajectory as GSD, extended XYZ, LAMMPS dump or LAMMPS data."""

from __future__ import annotations

import sys

import click

from ..export import FORMATS, TYPE_BY, ExportError, export, select_frames
from ..io import open_trajectory
from ._util import fail_error, force_option, guard_outputs
from .options import frame_names, frame_options, settings_from


@click.command("export")
@click.argument("trajectory", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Output file.")
@click.option("--format", "fmt", required=True, type=click.Choice(FORMATS),
              help="gsd (OVITO, HOOMD-blue, freud, VMD), xyz (extended XYZ), lammps-dump "
                   "(dump custom text), lammps-data (one frame, atom_style sphere).")
@click.option("--frames", "spec", default=None,
              show_default="every frame; the last (-1) for lammps-data",
              help="K (negative counts from the end), A:B:C (a Python slice of the frame "
                   "indices) or t=TIME (the frame nearest to TIME, in tau).")
@click.option("--types", "type_by", type=click.Choice(TYPE_BY), default="size",
              show_default=True,
              help="Particle types: diameter classes (size), or outside/band per frame "
                   "(band).")
@click.option("--size-classes", type=click.IntRange(min=1), default=3, show_default=True,
              help="Number of equal-width diameter classes for --types size.")
@click.option("--observables/--no-observables", default=True, show_default=True,
              help="Add local_phi (Voronoi), in_band and crack_distance per particle.")
@force_option
@frame_options
def export_cmd(trajectory: str, output: str, fmt: str, spec: str | None, type_by: str,
               size_classes: int, observables: bool, force: bool, **kwargs) -> None:
    """Write TRAJECTORY (a raftbox .h5 file) in a format the field's viewers and codes
    read, with per-particle observables to colour by (local packing fraction, in the
    band, distance to the nearest crack face; definitions in docs/export.md). The
    analysis options set how the band edges and cracks behind the observables are found,
    as in `raftan analyze`.

    Exits 2 with a one-line message on bad input (missing file, bad --frames, existing
    output without --force, an output that is the input).
    """
    quiet = kwargs["quiet"]
    settings = settings_from(kwargs, frame_names())
    guard_outputs([output], inputs=[trajectory], force=force)
    with open_trajectory(trajectory) as traj:
        try:
            if spec is None and fmt == "lammps-data":
                spec = "-1"
            frames = select_frames(spec, traj.time)

            def bar(frame_iter):
                with click.progressbar(frame_iter, length=len(frames), label="export",
                                       file=sys.stderr) as it:
                    yield from it

            written = export(traj, output, fmt, frames, type_by=type_by,
                             size_classes=size_classes, observables=observables,
                             settings=settings, progress=bar if settings.progress else None)
        except ExportError as exc:
            fail_error(exc, export_cmd, {"frames": "--frames"})
    if not quiet:
        click.echo(f"{output}: {fmt}, {len(written)} frame{'s' if len(written) != 1 else ''} "
                   f"of {traj.n_particles} particles", err=True)
