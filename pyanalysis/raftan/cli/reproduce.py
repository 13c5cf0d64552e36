"""``raftan reproduce``: a study run as a sweep, then measured against the paper's claims."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..sweep.run import check_folder, run_sweep
from ..sweep.file import RaftboxKeys, SweepError, find_raftbox, load_sweep
from ._util import fail, force_option, guard_outputs
from .options import check_run_options, run_options
from .sweep import interrupted


@click.command()
@click.argument("study_file", metavar="STUDY.toml", type=click.Path(dir_okay=False))
@click.option("-o", "--output", "outdir", required=True, type=click.Path(file_okay=False),
              help="Output folder: the sweep's (points/NAME/ per point, results.csv) and "
                   "report.md, report.html, report.json, report-figures/. Rerunning into it "
                   "redoes only the incomplete points.")
@run_options
@click.option("--no-run", is_flag=True, default=False, show_default="off",
              help="Run nothing: report on the points already complete in DIR (the others "
                   "count as not measured), e.g. while another raftan sweep writes DIR.")
@force_option
def reproduce(study_file: str, outdir: str, scheduler: str | None, workers: int | None,
              threads: int, raftbox_opt: str | None, quiet: bool, no_run: bool,
              force: bool) -> None:
    """Run the study STUDY.toml (a sweep file, with an optional [reproduce] table of report
    settings) through the sweep machinery, resumable and on Dask, then write DIR/report.md
    and DIR/report.html (figures inline): one row per claim of the paper (Bandi, Tallinen
    & Mahadevan, EPL 2011) with the paper's figure or statement, what the runs measure
    (mean ± standard error over runs, and which runs) and a verdict (holds / does not
    hold / not measured at this size) by the rule the report states (docs/reproduce.md),
    and the paper-style figures.

    An existing report needs --force; the points themselves are always resumed.
    Exit status: 0 when every point finished, 1 when some point failed (the report is
    written from the others), 2 on bad input (nothing is run or written), 130 when
    interrupted (Ctrl-C): the finished points are kept, and the same command resumes.
    """
    check_run_options(scheduler, workers)
    out = Path(outdir)
    # Refused before anything runs: an hour of runs must not end on an existing report.
    guard_outputs([out / "report.md", out / "report.html", out / "report.json",
                   out / "report-figures"],
                  inputs=[study_file], force=force)
    try:
        raftbox = find_raftbox(raftbox_opt)
        spec = load_sweep(study_file, RaftboxKeys.from_raftbox(raftbox))
        failed = []
        if no_run:
            if not out.is_dir():
                fail(f"-o {outdir}: no such folder (--no-run reports on an existing study)")
        else:
            check_folder(spec, outdir, [study_file, spec.base, raftbox], force)
            try:
                outcome = run_sweep(spec, outdir, raftbox, scheduler=scheduler,
                                    workers=workers, threads=threads,
                                    progress=not quiet and sys.stderr.isatty(),
                                    log=lambda m: click.echo(m, err=True))
            except KeyboardInterrupt:
                # An hour-long study stopped by Ctrl-C: say what it kept, as raftan sweep does.
                interrupted(spec, study_file, outdir, "reproduce")
            failed = [r["point"] for r in outcome.rows if r["status"] == "failed"]
        # Imported here: matplotlib and scipy only once the study is there.
        from ..reproduce.build import build_report
        from ..reproduce.document import write_report

        report = build_report(spec, out)
    except SweepError as exc:
        fail(str(exc))
    try:
        paths = write_report(report, out)
    except OSError as exc:
        fail(f"-o {outdir}: cannot write the report ({exc.strerror or exc})")
    verdicts = [c.verdict for c in report.claims]
    counts = ", ".join(f"{verdicts.count(v)} {v}" for v in dict.fromkeys(verdicts))
    click.echo(f"raftan reproduce: {len(report.claims)} claims ({counts}); wrote "
               f"{', '.join(paths)} and {len(report.figures)} figures")
    if failed:
        click.echo(f"raftan: {len(failed)} points failed (see their point.json): "
                   f"{', '.join(failed[:5])}{' ...' if len(failed) > 5 else ''}", err=True)
        sys.exit(1)
