"""``python -m ringfold.cli``: the ``ringfold`` command."""

from . import run

run()
