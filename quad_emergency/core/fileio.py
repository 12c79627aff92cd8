"""Read and validate YAML parameter files with errors that name the file, key and value.

Shared by the vehicle, map and scenario loaders so that every bad input fails the same way:
a subclass of :class:`ConfigError` (a ``ValueError``) whose message names what is wrong.
"""

import math
import os

import numpy as np
import yaml


class ConfigError(ValueError):
    """A parameter file or mapping is malformed; the message names the key and the value."""


def load_yaml_mapping(path, error=ConfigError):
    """Load ``path`` as a YAML mapping.

    Raises
    ------
    error
        If the file is missing, is not valid YAML, or its top level is not a mapping.
    """
    path = os.fspath(path)
    try:
        with open(path, 'r', encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except FileNotFoundError:
        raise error(f'{path}: no such file') from None
    except yaml.YAMLError as exc:
        raise error(f'{path}: not valid YAML: {exc}') from None
    except UnicodeDecodeError as exc:
        raise error(f'{path}: not a text file: {exc}') from None
    if not isinstance(data, dict):
        raise error(f'{path}: expected a mapping of keys at the top level, '
                    f'got {type(data).__name__}')
    return data


class Fields:
    """Typed access to a mapping that raises ``error`` naming ``where`` and the key.

    Parameters
    ----------
    data : dict
        The mapping read from a file.
    where : str
        Prefix for messages, e.g. the file name or ``"obstacle 'tower_1'"``.
    error : type
        The exception class to raise (a :class:`ConfigError` subclass).
    """

    def __init__(self, data, where, error=ConfigError):
        if not isinstance(data, dict):
            raise error(f'{where}: expected a mapping, got {type(data).__name__} {data!r}')
        self.data = data
        self.where = where
        self.error = error

    def fail(self, key, message):
        """Raise the configured error for ``key``."""
        raise self.error(f'{self.where}: {key}: {message}')

    def check_keys(self, required, optional=()):
        """Fail on a missing required key or on a key that is not known at all."""
        missing = [k for k in required if k not in self.data]
        if missing:
            raise self.error(f'{self.where}: missing key(s) {", ".join(missing)}')
        known = set(required) | set(optional)
        unknown = sorted(str(k) for k in self.data if k not in known)
        if unknown:
            raise self.error(f'{self.where}: unknown key(s) {", ".join(unknown)} '
                             f'(known: {", ".join(sorted(known))})')

    def real(self, key, default=None, *, positive=False, nonnegative=False):
        """Return ``data[key]`` as a finite float (bools and strings are errors)."""
        value = self.data.get(key, default)
        return self._check_real(key, value, positive, nonnegative)

    def vector(self, key, length, default=None, *, positive=False, nonnegative=False):
        """Return ``data[key]`` as a tuple of ``length`` finite floats."""
        value = self.data.get(key, default)
        if not isinstance(value, (list, tuple)):
            self.fail(key, f'expected a list of {length} numbers, got {value!r}')
        if len(value) != length:
            self.fail(key, f'expected {length} numbers, got {len(value)}: {value!r}')
        return tuple(self._check_real(f'{key}[{i}]', v, positive, nonnegative)
                     for i, v in enumerate(value))

    def integer(self, key, default=None, *, minimum=None):
        """Return ``data[key]`` as an int (bools, floats and strings are errors)."""
        value = self.data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, f'expected an integer, got {type(value).__name__} {value!r}')
        if minimum is not None and value < minimum:
            self.fail(key, f'expected an integer >= {minimum}, got {value!r}')
        return value

    def boolean(self, key, default=None):
        """Return ``data[key]`` as a bool (``true``/``false`` in YAML; 0/1 are errors)."""
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            self.fail(key, f'expected true or false, got {value!r}')
        return value

    def text(self, key, default=None):
        """Return ``data[key]`` as a non-empty string."""
        value = self.data.get(key, default)
        if not isinstance(value, str) or not value.strip():
            self.fail(key, f'expected a non-empty string, got {value!r}')
        return value

    def _check_real(self, key, value, positive, nonnegative):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f'expected a number, got {type(value).__name__} {value!r}')
        value = float(value)
        if not math.isfinite(value):
            self.fail(key, f'must be finite, got {value!r}')
        if positive and value <= 0.0:
            self.fail(key, f'must be > 0, got {value!r}')
        if nonnegative and value < 0.0:
            self.fail(key, f'must be >= 0, got {value!r}')
        return value


def replace_from_mapping(base, data, where, error, prefix, vectors=(), raw=(), readers=None):
    """Return ``dataclasses.replace(base, ...)`` with the values of ``data``, each checked.

    Keys must be fields of ``base``; a key in ``vectors`` is read as 3 numbers, in ``raw`` as
    it is (the dataclass's own validation checks it), in ``readers`` by
    ``readers[key](fields, key)``, and any other as a finite number. A validation error from
    the dataclass, which names ``prefix``, is re-raised naming ``where`` instead.
    """
    from dataclasses import fields as dataclass_fields, replace
    f = Fields(data, where, error)
    f.check_keys((), tuple(field.name for field in dataclass_fields(base)))
    readers = readers or {}
    values = {}
    for key in data:
        if key in readers:
            values[key] = readers[key](f, key)
        elif key in vectors:
            values[key] = f.vector(key, 3)
        elif key in raw:
            values[key] = data[key]
        else:
            values[key] = f.real(key)
    try:
        return replace(base, **values)
    except error as exc:
        raise error(str(exc).replace(f'{prefix}:', f'{where}:', 1)) from None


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
