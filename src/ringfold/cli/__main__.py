"""``python -m ringfold.cli``: the ``ringfold`` command."""

from . import main

main()
