"""botlab.cli: the ``botlab`` command line (``app``) and its subcommands
(``commands/``, one module each).  ``python -m botlab.cli`` runs it too."""

from botlab.cli.app import main

__all__ = ["main"]
