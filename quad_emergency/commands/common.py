"""Helpers shared by the subcommands: common options and JSON output."""

import json
import math

import numpy as np


def add_vehicle_option(parser):
    """Add ``--vehicle FILE`` (default: the shipped config/vehicle.yaml)."""
    parser.add_argument('--vehicle', metavar='FILE', default=None,
                        help='vehicle file (default: config/vehicle.yaml)')


def to_jsonable(value):
    """Convert numpy scalars/arrays (and NaN/inf) to plain JSON values (NaN -> null)."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    return value


def print_json(obj):
    """Print ``obj`` as indented JSON."""
    print(json.dumps(to_jsonable(obj), indent=2))
