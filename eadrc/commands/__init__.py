"""Subcommands of the ``eadrc`` CLI, one module each (``register(subparsers)``)."""
