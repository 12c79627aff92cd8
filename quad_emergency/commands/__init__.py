"""Subcommands of the ``quad-emergency`` CLI; each module has ``register(subparsers)``."""
