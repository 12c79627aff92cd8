"""Helpers shared by the subcommands: common options and JSON output."""

import json

from ..core.fileio import to_jsonable

__all__ = ['add_vehicle_option', 'print_json', 'to_jsonable']


def add_vehicle_option(parser):
    """Add ``--vehicle FILE`` (default: the shipped config/vehicle.yaml)."""
    parser.add_argument('--vehicle', metavar='FILE', default=None,
                        help='vehicle file (default: config/vehicle.yaml)')


def print_json(obj):
    """Print ``obj`` as indented JSON."""
    print(json.dumps(to_jsonable(obj), indent=2))
