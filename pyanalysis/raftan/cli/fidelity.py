"""``raftan fidelity``: the fidelity study's table and figures from its sweep folders."""

from __future__ import annotations

import csv
from pathlib import Path

import click

from ._util import fail, force_option, guard_outputs

OUTPUTS = ("results.csv", "table.md", "phase_diagram.png", "vs_dgamma.png", "variants.png")


@click.command()
@click.argument("study_file", metavar="STUDY.toml", type=click.Path(dir_okay=False))
@click.argument("folders", metavar="DIR...", nargs=-1, required=True,
                type=click.Path(file_okay=False))
@click.option("-o", "--output", "outdir", required=True, type=click.Path(file_okay=False),
              help="Output folder (made if absent): results.csv, table.md, "
                   "phase_diagram.png, vs_dgamma.png, variants.png.")
@click.option("--no-measures", is_flag=True, default=False, show_default="off",
              help="Leave out the band measures (no run.h5 is read): raftan analyze's "
                   "values only.")
@click.option("--previous", "previous", type=click.Path(dir_okay=False), default=None,
              help="An earlier results.csv of this study (e.g. the committed "
                   "docs/fidelity/results.csv): its finished rows stand for the planned "
                   "points no folder holds, so a study whose run folders are gone keeps "
                   "what it measured. It may be the one -o replaces (read first).")
@force_option
def fidelity(study_file: str, folders: tuple[str, ...], outdir: str, no_measures: bool,
             previous: str | None, force: bool) -> None:
    """Tabulate and plot the fidelity study STUDY.toml (docs/fidelity.md) from the sweep
    folders DIR... it ran into: the first is the study's own, the others (e.g. the 200 d
    reproduction study) stand for the planned points whose configuration they hold (the
    same --set overrides); the first folder holding a finished point wins. Adds to raftan
    analyze's values the band measures of each point's last frame and of t*: the uncracked
    band's Voronoi packing, the mean crack depth over W, the cracked fraction of the
    perimeter (raftan.bandmeasures). Works on a study still running: planned points not
    finished are "missing" in the table and the figures. With --previous, a point no
    folder holds keeps its row of an earlier table.

    Exit status: 0, or 2 on bad input (nothing written).
    """
    from ..fidelity.plots import save_figures
    from ..fidelity.study import collect, load_plan, read_previous, write_markdown, write_table

    try:
        plan = load_plan(study_file)
    except (OSError, ValueError) as exc:
        fail(f"{study_file}: {getattr(exc, 'strerror', None) or exc}")
    roots = [Path(f) for f in folders]
    for r in roots:
        if not (r / "points").is_dir():
            fail(f"{r}: not a sweep folder (no points/)")
    out = Path(outdir)
    # A sweep folder's own results.csv is an input too: -o into it never replaces it.
    guard_outputs([out / n for n in OUTPUTS], force=force,
                  inputs=[study_file, *folders, *(r / "results.csv" for r in roots)])
    earlier = None
    if previous is not None:
        try:
            earlier = read_previous(plan, previous)
        except (OSError, ValueError, csv.Error) as exc:
            fail(f"--previous {previous}: {getattr(exc, 'strerror', None) or exc}")
    rows = collect(plan, roots, measures=not no_measures,
                   log=lambda m: click.echo(m, err=True), previous=earlier)
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_table(out / "results.csv", rows)
        write_markdown(out / "table.md", rows, plan)
        paths = [str(out / "results.csv"), str(out / "table.md")]
        paths += save_figures(rows, plan, out)
    except OSError as exc:
        fail(f"-o {outdir}: cannot write ({exc.strerror or exc})")
    done = sum(r["status"] in ("ok", "not_jammed") for r in rows)
    click.echo(f"raftan fidelity: {done} of {len(rows)} planned runs finished; wrote "
               f"{', '.join(paths)}")
