"""``raftan info``: what a trajectory file holds, or, without one, which raftan and raftbox
are installed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import click

from .. import __version__
from ..build_info import locate_raftbox, raftan_build
from ..io import open_trajectory
from ._util import write_json
from ..report import info_dict, info_text


def _installation() -> dict:
    """raftan's version, build and place; the raftbox a sweep would run (--raftbox aside) and
    the first line of its --version, which names its build."""
    build, kind = raftan_build()
    found = locate_raftbox()
    raftbox = None
    if found is not None:
        what, path = found
        try:
            out = subprocess.run([str(path), "--version"], capture_output=True, text=True,
                                 timeout=60)
            version = out.stdout.splitlines()[0] if out.returncode == 0 and out.stdout else (
                f"--version failed (exit {out.returncode})")
        except (OSError, subprocess.SubprocessError) as exc:
            version = f"cannot run ({exc})"
        raftbox = {"path": str(path), "found_as": what, "version": version}
    return {"raftan": {"version": __version__, "build": build, "kind": kind,
                       "path": str(Path(__file__).resolve().parents[1]),
                       "python": sys.executable},
            "raftbox": raftbox}


def _installation_text(d: dict) -> str:
    r = d["raftan"]
    lines = [f"raftan {r['version']} (build {r['build']}, {r['kind']}) at {r['path']}",
             f"python {r['python']}"]
    rb = d["raftbox"]
    lines.append(f"raftbox {rb['path']} ({rb['found_as']}): {rb['version']}" if rb else
                 "raftbox: not found (pip install the raftbox wheel or build it with make; "
                 "sweeps can take --raftbox PATH)")
    return "\n".join(lines)


@click.command()
@click.argument("trajectory", type=click.Path(dir_okay=True), required=False)
@click.option("--json", "as_json", is_flag=True, default=False, show_default="off",
              help="Print the information as JSON on stdout.")
def info(trajectory: str | None, as_json: bool) -> None:
    """Show what TRAJECTORY holds: frames (complete and stored), particles, time range,
    front radius, units, every run parameter and whether the run completed. A truncated
    file is described (its incomplete frames are counted), not refused; an incomplete run
    (interrupted, failed or killed) gets a warning line on stderr.

    Without TRAJECTORY: which raftan this is (its version, build and kind: wheel or
    checkout) and which raftbox sweeps and studies run without --raftbox, with its build."""
    if trajectory is None:
        d = _installation()
        if as_json:
            write_json(d, "-")
        else:
            click.echo(_installation_text(d))
        return
    with open_trajectory(trajectory) as traj:
        d = info_dict(traj)
    for line in d["warnings"]:
        click.echo(f"raftan: warning: {line}", err=True)
    if as_json:
        write_json(d, "-")
    else:
        click.echo(info_text(d))
