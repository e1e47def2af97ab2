"""``python -m hil`` is the ``hil`` command."""

from hil.cli.main import cli

cli()
