"""Command-line entry point ``quad-emergency`` (argparse with one module per subcommand).

Each module in :mod:`quad_emergency.commands` defines ``register(subparsers)``, which adds its
parser and sets ``func(args) -> int`` as the handler.
"""

import argparse
import importlib
import sys

from .core.fileio import ConfigError

COMMAND_MODULES = ('hover', 'design', 'bench', 'landing', 'plan', 'simulate', 'mission',
                   'demo')


def build_parser():
    """Return the top-level parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog='quad-emergency',
        description='Emergency landing of a quadcopter after a rotor failure.')
    subparsers = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name in COMMAND_MODULES:
        importlib.import_module(f'{__package__}.commands.{name}').register(subparsers)
    return parser


def main(argv=None):
    """Run the CLI; bad input files exit with status 2 and a one-line message."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ConfigError, FileNotFoundError) as exc:
        print(f'quad-emergency {args.command}: error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
