"""Helpers shared by the subcommands: argument types, common options, exit codes, JSON output.

Every subcommand takes its numbers, rotor lists and paths through the ``argparse`` types here,
so that a bad value is refused at parse time with ``quad-emergency CMD: error: argument
--NAME: ...`` and exit status 2, before anything runs or is written.
"""

import argparse
import json
import math
import os

from ..core.fileio import to_jsonable

__all__ = ['EXIT_CODES', 'FailedRotors', 'MAX_SEED', 'PLOT_EXTENSIONS', 'UsageError',
           'add_failed_rotor_option', 'add_vehicle_option', 'bounded_float', 'bounded_int',
           'check_failed_rotors', 'check_vehicle_can_fly', 'exit_code', 'finite_float',
           'input_file', 'output_dir', 'output_file', 'plot_file', 'print_json', 'to_jsonable']

#: Exit status of every subcommand, by outcome (README "Exit codes").
EXIT_CODES = {'landed': 0, 'completed': 0, 'crashed': 1, 'collision': 1, 'diverged': 1,
              'timeout': 1, 'airborne': 1}

#: Figure formats the ``--plot`` options write (matplotlib's Agg backend).
PLOT_EXTENSIONS = ('.png', '.pdf', '.svg')

#: Largest ``--seed`` (numpy and OMPL take 32-bit seeds).
MAX_SEED = 2 ** 32 - 1


class UsageError(ValueError):
    """Command-line arguments contradict each other; the message names them and the values."""


def exit_code(outcome):
    """Return the exit status of a run's ``outcome``: 0 landed/completed, 1 otherwise.

    Raises
    ------
    KeyError
        For an outcome the policy does not know (a bug: a new outcome needs its code).
    """
    return EXIT_CODES[outcome]


# -- argparse types ---------------------------------------------------------------------------
def _typed(name, check):
    """Name an argparse type function (argparse prints the name in 'invalid NAME value')."""
    check.__name__ = name
    return check


def bounded_float(minimum=None, maximum=None, *, open_minimum=False, unit=''):
    """Return an argparse type: a finite float in ``[minimum, maximum]``.

    Parameters
    ----------
    minimum, maximum : float, optional
        Bounds (None: unbounded on that side).
    open_minimum : bool
        Exclude ``minimum`` itself (``> minimum``).
    unit : str
        Unit for the message, e.g. ``' m'``.
    """
    def check(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected a number, got {text!r}') from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f'must be finite, got {text!r}')
        if minimum is not None and (value <= minimum if open_minimum else value < minimum):
            raise argparse.ArgumentTypeError(
                f'must be {">" if open_minimum else ">="} {minimum:g}{unit}, got {text}')
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f'must be <= {maximum:g}{unit}, got {text}')
        return value
    return _typed('number', check)


#: A finite float (no NaN, no inf).
finite_float = bounded_float()


def bounded_int(minimum, maximum):
    """Return an argparse type: an integer in ``[minimum, maximum]`` (sizes, counts, seeds)."""
    def check(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected an integer, got {text!r}') from None
        if not minimum <= value <= maximum:
            raise argparse.ArgumentTypeError(f'must be in [{minimum}, {maximum}], got {value}')
        return value
    return _typed('integer', check)


def _writable_parent(path):
    """Return an error text if ``path`` cannot be created: its nearest existing ancestor is no
    writable folder; None if it can."""
    parent = os.path.dirname(os.path.abspath(path))
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        return f'lies below {parent!r}, which is a file, not a folder'
    if not os.access(parent, os.W_OK | os.X_OK):
        return f'cannot be created: {parent!r} is not writable'
    return None


def output_dir(text):
    """Argparse type: a folder to write into (existing, or creatable; not a file)."""
    if not text.strip():
        raise argparse.ArgumentTypeError('expected a folder, got an empty path')
    if os.path.exists(text):
        if not os.path.isdir(text):
            raise argparse.ArgumentTypeError(f'{text!r} is an existing file, not a folder')
        if not os.access(text, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f'{text!r} is not writable')
        return text
    problem = _writable_parent(text)
    if problem:
        raise argparse.ArgumentTypeError(f'{text!r} {problem}')
    return text


def output_file(extensions):
    """Return an argparse type: a file to write with one of ``extensions`` (not a folder)."""
    def check(text):
        if not text.strip():
            raise argparse.ArgumentTypeError('expected a file name, got an empty path')
        if os.path.isdir(text) or text.endswith(os.sep):
            raise argparse.ArgumentTypeError(f'{text!r} is a folder; give a file name '
                                             f'ending in {" or ".join(extensions)}')
        extension = os.path.splitext(text)[1].lower()
        if extension not in extensions:
            raise argparse.ArgumentTypeError(
                f'{text!r}: unsupported extension {extension or "(none)"!r}; use '
                f'{" or ".join(extensions)}')
        problem = _writable_parent(text)
        if problem:
            raise argparse.ArgumentTypeError(f'{text!r} {problem}')
        return text
    return _typed('file', check)


#: A figure file (``--plot``): .png, .pdf or .svg.
plot_file = output_file(PLOT_EXTENSIONS)


def input_file(text):
    """Argparse type: an existing readable file (not a folder)."""
    if not os.path.exists(text):
        raise argparse.ArgumentTypeError(f'{text!r}: no such file')
    if os.path.isdir(text):
        raise argparse.ArgumentTypeError(f'{text!r} is a folder, expected a YAML file')
    if not os.access(text, os.R_OK):
        raise argparse.ArgumentTypeError(f'{text!r}: permission denied')
    return text


# -- failed rotors ----------------------------------------------------------------------------
def check_failed_rotors(rotors, allow_adjacent=False):
    """Return ``rotors`` as a tuple if it is one rotor 1-4 or two opposing rotors.

    Parameters
    ----------
    rotors : sequence of int
        1-based rotor numbers.
    allow_adjacent : bool
        Accept two adjacent rotors (the trim then reports that no relaxed hover exists).

    Raises
    ------
    quad_emergency.core.trim.TrimInputError
        For a number outside 1-4, a repeated rotor, more than two rotors, or (unless
        ``allow_adjacent``) two adjacent rotors.
    """
    from ..core.trim import TrimInputError, rotor_roles
    rotors = tuple(rotors)
    adjacent, _ = rotor_roles(rotors)        # the one home of the 1-4 / distinct / <= 2 rule
    if adjacent is None and not allow_adjacent:
        raise TrimInputError(f'rotors {list(rotors)} are adjacent; give one rotor or two '
                             f'opposing ones (1 3 or 2 4)')
    return rotors


class FailedRotors(argparse.Action):
    """Argparse action for ``--failed-rotor N [N]``: checked by :func:`check_failed_rotors`.

    ``0`` alone means "no failure" when the option was added with ``allow_none=True``.
    """

    def __init__(self, *args, allow_none=False, allow_adjacent=False, **kwargs):
        self.allow_none = allow_none
        self.allow_adjacent = allow_adjacent
        super().__init__(*args, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        """Check ``values`` and store them as a list."""
        from ..core.trim import TrimInputError
        values = [values] if isinstance(values, int) else list(values)
        if self.allow_none and values == [0]:
            setattr(namespace, self.dest, values)
            return
        try:
            check_failed_rotors(values, self.allow_adjacent)
        except TrimInputError as exc:
            raise argparse.ArgumentError(self, str(exc)) from None
        setattr(namespace, self.dest, values if self.nargs else values[0])


def add_failed_rotor_option(parser, default=(4,), *, several=True, allow_none=False,
                            allow_adjacent=False, help=None):
    """Add ``--failed-rotor N [N]`` (one rotor 1-4, or two opposing; ``several=False``: one)."""
    text = help or ('failed rotor(s) 1-4: one rotor or two opposing'
                    + (', 0 for none' if allow_none else '')
                    + (f' (default: {" ".join(map(str, default))})' if default else ''))
    parser.add_argument('--failed-rotor', type=bounded_int(0 if allow_none else 1, 4),
                        nargs='+' if several else None, metavar='N', action=FailedRotors,
                        allow_none=allow_none, allow_adjacent=allow_adjacent,
                        default=(list(default) if several else default[0]) if default else None,
                        help=text)


def check_vehicle_can_fly(vehicle, failed_rotors=(), controller_config=None, where='vehicle'):
    """Check before a closed-loop run that the flight controller can be built for ``vehicle``.

    The controller builds the gain schedules of ``precompute_failures`` (every single rotor
    by default) at start-up, and one for ``failed_rotors`` when it is declared; each needs a
    feasible relaxed hover at the controller's rho.

    Parameters
    ----------
    vehicle : Vehicle
    failed_rotors : sequence of int
        The run's failed rotors (1-based; empty for none).
    controller_config : str, optional
        Controller file (default: the shipped config/controller.yaml).
    where : str
        Prefix of the message (the vehicle file).

    Raises
    ------
    quad_emergency.core.trim.InfeasibleVehicle
        Naming the first rotor without a relaxed hover and why, or the four-rotor hover.
    """
    from ..core.control import load_controller_config
    from ..core.trim import check_hover_capability
    config = load_controller_config(controller_config)
    rho = config.fault_tolerant.rho
    own = [tuple(failed_rotors)] if failed_rotors else []
    check_hover_capability(vehicle, own, rho, where)          # the run's failure first
    prepared = [(k,) for k in config.precompute_failures if (k,) not in own]
    if prepared:
        rotors = ', '.join(str(k) for (k,) in prepared)
        check_hover_capability(vehicle, prepared, rho,
                               f'{where} (the controller prepares gain schedules for a failure '
                               f'of rotor {rotors}{" too" if own else ""}: precompute_failures '
                               'of its config)')


def add_vehicle_option(parser):
    """Add ``--vehicle FILE`` (default: the shipped config/vehicle.yaml)."""
    parser.add_argument('--vehicle', metavar='FILE', default=None, type=input_file,
                        help='vehicle file (default: config/vehicle.yaml)')


def print_json(obj):
    """Print ``obj`` as indented JSON (NaN and inf become null; never invalid JSON)."""
    print(json.dumps(to_jsonable(obj), indent=2, allow_nan=False))
