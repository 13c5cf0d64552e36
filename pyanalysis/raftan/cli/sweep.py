"""``raftan sweep``: a parameter study, every point run by raftbox and analysed on Dask."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..sweep.study import build_series, write_summary
from ..sweep.run import check_folder, measured_elsewhere, measured_points, plan, run_sweep
from ..sweep.file import RaftboxKeys, Sweep, SweepError, find_raftbox, load_sweep
from ._util import fail, force_option
from .options import check_run_options, run_options


@click.command()
@click.argument("sweep_file", metavar="SWEEP.toml", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "outdir", required=True, type=click.Path(file_okay=False),
              help="Output folder: points/NAME/ per point, results.csv, summary.csv, "
                   "figures. Rerunning the same sweep file into it redoes only the "
                   "incomplete points; a folder that is not this sweep's needs --force.")
@run_options
@click.option("--dry-run", is_flag=True, default=False, show_default="off",
              help="Check the sweep file and list every point with what it needs; run nothing.")
@click.option("--skip-measured", "measured_in", multiple=True,
              type=click.Path(dir_okay=False),
              help="A results table (raftan sweep's or raftan fidelity's results.csv, e.g. "
                   "a committed one): the points it lists as finished are not run here, "
                   "so a study whose run folders are gone runs only what it still lacks. "
                   "Repeatable.")
@force_option
def sweep(sweep_file: str, outdir: str, scheduler: str | None, workers: int | None,
          threads: int, raftbox_opt: str | None, dry_run: bool, measured_in: tuple[str, ...],
          quiet: bool, force: bool) -> None:
    """Run the parameter study of SWEEP.toml: each point of its grid is run by raftbox
    (--set section.key=value over the base INI) and analysed; writes DIR/results.csv (one
    row per point), DIR/summary.csv (means and standard deviations over seeds) and the
    figures DIR/N_vs_KEY.png and DIR/RW_vs_KEY.png against the swept key (phi_init when
    the grid varies it, else its first key other than the seed, e.g. N_vs_dgamma.png).

    Exit status: 0 when every point finished (jammed or not), 1 when some point failed
    (the others are done and recorded), 2 on bad input (nothing is run), 130 when
    interrupted (Ctrl-C): the finished points are kept, and the same command resumes.
    """
    check_run_options(scheduler, workers)
    try:
        raftbox = find_raftbox(raftbox_opt)
        spec = load_sweep(sweep_file, RaftboxKeys.from_raftbox(raftbox))
        measured = frozenset().union(*(measured_points(p) for p in measured_in))
        check_folder(spec, outdir, [sweep_file, spec.base, raftbox, *measured_in], force)
        if dry_run:
            for point, _, state in plan(spec, Path(outdir).resolve()):
                if measured_elsewhere(point, state, measured):
                    click.echo(f"{point.name}\tskip\tfinished in --skip-measured")
                else:
                    click.echo(f"{point.name}\t{state.todo}\t{state.why}")
            return
        try:
            outcome = run_sweep(spec, outdir, raftbox, scheduler=scheduler, workers=workers,
                                threads=threads, progress=not quiet and sys.stderr.isatty(),
                                log=lambda m: click.echo(m, err=True), measured=measured)
        except KeyboardInterrupt:
            # click would print a bare "Aborted!" and exit 1, which means "some point failed".
            interrupted(spec, sweep_file, outdir, "sweep")
    except SweepError as exc:
        fail(str(exc))
    series = build_series(outcome.rows, [k for k, _ in spec.grid])
    out = Path(outdir).resolve()
    write_summary(out / "summary.csv", series)
    files = outcome.files + [str(out / "summary.csv")]
    if any(p.stats.get("N") or p.stats.get("R_star") for s in series for p in s.points):
        from ..sweep.plots import save_figures  # matplotlib only when there is a figure

        files += save_figures(series, out)
    else:
        click.echo("raftan sweep: no jammed run: no figure", err=True)
    status = [r["status"] for r in outcome.rows]
    counts = ", ".join(f"{status.count(s)} {s}" for s in ("ok", "not_jammed", "failed")
                       if status.count(s))
    elsewhere = f", {outcome.elsewhere} measured elsewhere" if outcome.elsewhere else ""
    click.echo(f"raftan sweep: {outcome.total} points ({counts}); ran {outcome.ran}, "
               f"{outcome.skipped} already complete{elsewhere}; wrote {', '.join(files)}")
    if outcome.failed or status.count("failed"):
        failed = [r["point"] for r in outcome.rows if r["status"] == "failed"]
        click.echo(f"raftan: {len(failed)} points failed (see their point.json): "
                   f"{', '.join(failed[:5])}{' ...' if len(failed) > 5 else ''}", err=True)
        sys.exit(1)


EXIT_INTERRUPTED = 130  # 128 + SIGINT, as raftbox and the shell report an interrupt


def interrupted(spec: Sweep, sweep_file: str, outdir: str, command: str) -> None:
    """Say what an interrupted sweep (of ``raftan COMMAND``: sweep or reproduce) kept and how
    to resume it, then exit 130."""
    try:
        done = sum(state.todo == "done" for _, _, state in plan(spec, Path(outdir).resolve()))
    except (SweepError, OSError):
        done = None
    kept = (f"{done} of {len(spec.points())} points are complete and kept" if done is not None
            else "the complete points are kept")
    click.echo(f"raftan: interrupted: {kept} in {outdir} (results.csv lists them; the runs "
               f"cut short are removed and run again); resume with: raftan {command} "
               f"{sweep_file} -o {outdir}", err=True)
    sys.exit(EXIT_INTERRUPTED)
