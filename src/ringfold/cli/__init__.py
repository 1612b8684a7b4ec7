"""The ``ringfold`` command line: a thin layer over the Python API.

One module per command group: :mod:`~ringfold.cli.fold` (``fold``, ``range``,
``validate``), :mod:`~ringfold.cli.fe` (``fe export|run``, ``compare``),
:mod:`~ringfold.cli.study` (``study``, ``export``), :mod:`~ringfold.cli.sweep`
(``sweep``, ``design-map``, ``inverse``); :mod:`~ringfold.cli.options` (the shared
options), :mod:`~ringfold.cli.build` (option values to specifications, the units of
:mod:`ringfold.units`) and :mod:`~ringfold.cli.output` (progress, summaries, files).

Units on the command line are the source study's: lengths in mm, ``E`` in GPa; the
Python API underneath is SI. Progress goes to stderr; ``--json`` prints only JSON on
stdout. Bad input exits with status 2 and a message naming the bad value and the
allowed range. Command modules import the numerics inside the commands, so ``--help``
and argument errors stay light.
"""

from __future__ import annotations

import atexit
import os
import sys
import threading

import click

from .fe import compare, fe
from .fold import fold, range_, validate
from .serve import serve
from .states import atlas, branches, states
from .study import export, study
from .sweep import design_map, inverse, sweep
from .template import template

__all__ = ["main", "run"]


class _Ringfold(click.Group):
    """The command group; it records the command line for the outputs' provenance."""

    def parse_args(self, ctx, args):
        ctx.meta["ringfold.argv"] = ["ringfold", *args]
        return super().parse_args(ctx, args)

    def invoke(self, ctx):
        from ..provenance import recording_command

        with recording_command(ctx.meta.get("ringfold.argv", ["ringfold"])):
            return super().invoke(ctx)


@click.group(cls=_Ringfold, context_settings={"help_option_names": ["-h", "--help"], "show_default": True})
@click.version_option(package_name="ringfold")
def main() -> None:
    """Snap-folding of elastic rings (ring origami)."""


for _command in (fold, range_, validate, states, branches, atlas, fe, compare, study, export, sweep, inverse,
                 design_map, serve, template):
    main.add_command(_command)


def run() -> None:
    """The ``ringfold`` console script (and ``python -m ringfold.cli``): :func:`main`, then a quick exit.

    After a command that loaded numba, Python's own teardown (freeing numba's typing
    registries and compiled-code objects, one by one) takes 0.2-0.3 s on a 2-core machine,
    as long as the rest of a small command's start-up. When the command has returned (its
    files written and closed), the process runs the exit handlers (``atexit``: logging,
    pending ``weakref.finalize`` clean-ups), flushes its output and ends at once with the
    command's status; where numba was not loaded, another thread still runs, or the
    output cannot be flushed, it exits the normal way.
    """
    try:
        main()  # standalone mode: always ends in SystemExit
        code = 0
    except SystemExit as exc:
        code = exc.code
    if "numba" not in sys.modules or threading.active_count() > 1 or not (code is None or isinstance(code, int)):
        sys.exit(code)
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed pipe, say: let the interpreter report it
        sys.exit(code)
    os._exit(code or 0)
