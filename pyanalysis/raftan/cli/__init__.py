"""The ``raftan`` command: a click group with one module per subcommand.

Bad input (missing, empty or truncated file, not HDF5, not a raftbox trajectory, an output
that exists without ``--force`` or is one of the inputs) ends with one line
``raftan: error: ...`` on stderr and exit code 2, never a traceback; a run that did not jam
is a result (exit 0); ``compare`` and ``ensemble --against`` exit 1 when a difference exceeds
its tolerance.
"""

from __future__ import annotations

import click

from .. import __version__
from ..errors import RaftanError
from ._util import EXIT_BAD_INPUT, fail, fail_error, fail_usage  # noqa: F401  (API)


class RaftanGroup(click.Group):
    """Group that turns a :class:`~raftan.errors.RaftanError` into the one-line error, its
    parameters named by the subcommand's options, and exit 2; and click's own errors (a
    usage error, a bad option value) into the same one line instead of a usage block."""

    def make_context(self, *args, **kwargs) -> click.Context:
        try:
            return super().make_context(*args, **kwargs)
        except click.ClickException as exc:
            fail_usage(exc)

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except RaftanError as exc:
            fail_error(exc, self.get_command(ctx, ctx.invoked_subcommand or "") or self)
        except click.ClickException as exc:
            fail_usage(exc)


@click.group(cls=RaftanGroup, context_settings={"help_option_names": ["-h", "--help"],
                                                "show_default": True})
@click.version_option(__version__, prog_name="raftan")
def main() -> None:
    """Analyse raftbox trajectories: compaction band, jamming, wedge cracks."""


from . import (analyze, compare, ensemble, eos, export, fidelity, image, info,  # noqa: E402
               plot, render, reproduce, sweep)  # (register the subcommands)

main.add_command(analyze.analyze)
main.add_command(compare.compare)
main.add_command(ensemble.ensemble)
main.add_command(eos.eos)
main.add_command(export.export_cmd)
main.add_command(fidelity.fidelity)
main.add_command(image.image)
main.add_command(info.info)
main.add_command(plot.plot)
main.add_command(render.render_cmd)
main.add_command(reproduce.reproduce)
main.add_command(sweep.sweep)
