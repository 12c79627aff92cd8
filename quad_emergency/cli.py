"""Command-line entry point ``quad-emergency`` (argparse with one module per subcommand).

Each module in :mod:`quad_emergency.commands` defines ``register(subparsers)``, which adds its
parser and sets ``func(args) -> int`` as the handler.

Exit codes (the same for every subcommand, README "Exit codes"): 0 success (landed,
completed, found); 1 a valid run with a negative result (crashed, collision, diverged,
timeout, no path, no spot, no feasible hover); 2 bad input, reported on one line
``quad-emergency CMD: error: ...`` on stderr. Argument errors are caught by the argparse types
of :mod:`quad_emergency.commands.common`; the core's domain exceptions (:func:`domain_errors`)
are mapped here, in one place. Any other exception is a bug and keeps its traceback.
"""

import argparse
import importlib
import os
import sys

COMMAND_MODULES = ('hover', 'design', 'bench', 'landing', 'plan', 'simulate', 'mission',
                   'launch', 'replay', 'check_vehicle', 'campaign', 'demo')

EXIT_CODES_EPILOG = ('exit status: 0 success (landed, completed, found); 1 a valid run with a '
                     'negative result (crashed, collision, diverged, timeout, no path, no '
                     'spot, infeasible hover); 2 bad input (one line on stderr)')


class Parser(argparse.ArgumentParser):
    """Argument parser whose usage errors are one line ``PROG: error: MESSAGE`` and exit 2."""

    def error(self, message):
        """Print ``PROG: error: MESSAGE`` (no usage block) and exit with status 2."""
        self.exit(2, f'{self.prog}: error: {message}\n')


def domain_errors():
    """Return the core's exception classes that mean bad input (exit 2, one line).

    Imported on demand (the ``except`` clause evaluates this only when an exception is
    raised) so that ``--help`` does not import OMPL or python-control.
    """
    from .commands.common import UsageError
    from .core.control import ControlDesignError
    from .core.fileio import ConfigError
    from .core.landing import LandingError
    from .core.maps import PositionNotFree
    from .core.planning import PlanningError
    from .core.trim import InfeasibleVehicle, TrimInputError
    from .ros.bag import RecordingError        # no rclpy import: a file that is no recording
    return (ConfigError, TrimInputError, InfeasibleVehicle, LandingError, PlanningError,
            ControlDesignError, PositionNotFree, UsageError, FileNotFoundError, RecordingError)


def build_parser():
    """Return the top-level parser with every subcommand registered."""
    parser = Parser(
        prog='quad-emergency',
        description='Emergency landing of a quadcopter after a rotor failure.',
        epilog=EXIT_CODES_EPILOG)
    subparsers = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name in COMMAND_MODULES:
        importlib.import_module(f'{__package__}.commands.{name}').register(subparsers)
    for sub in subparsers.choices.values():
        sub.epilog = sub.epilog or EXIT_CODES_EPILOG
    return parser


def main(argv=None):
    """Run the CLI and return its exit status (0, 1 or 2; see the module docstring)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:      # --help (0) or a usage error (2), already printed
        return 0 if exc.code is None else int(exc.code)
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()
        return code
    except domain_errors() as exc:
        print(f'quad-emergency {args.command}: error: {" ".join(str(exc).split())}',
              file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader of stdout closed it (e.g. `| head`): it has what it wanted. Point stdout
        # at /dev/null so the interpreter's final flush does not raise again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == '__main__':
    sys.exit(main())
