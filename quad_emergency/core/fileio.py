"""Read and validate YAML parameter files with errors that name the file, key and value.

Shared by the vehicle, map and scenario loaders so that every bad input fails the same way:
a subclass of :class:`ConfigError` (a ``ValueError``) whose message names what is wrong.
"""

import copy
import functools
import math
import os
import re

import numpy as np
import yaml


class ConfigError(ValueError):
    """A parameter file or mapping is malformed; the message names the key and the value."""


#: YAML 1.2 core-schema numbers: ``1e12`` and ``1.0e12`` are floats, ``012`` is twelve.
_YAML12_INT = re.compile(r'^[-+]?(?:[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$')
_YAML12_FLOAT = re.compile(r'^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?'
                           r'|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$')


class StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2 numbers and an error on a duplicate mapping key.

    YAML 1.1 (PyYAML's default) reads ``1e12`` as a string and ``012`` as octal ten, and a
    repeated key silently keeps the last value; here ``1e12`` is a float, ``012`` is twelve
    and a repeated key is a :class:`yaml.constructor.ConstructorError` at its line.
    """

    yaml_implicit_resolvers = {
        first: [(tag, regexp) for tag, regexp in resolvers
                if tag not in ('tag:yaml.org,2002:int', 'tag:yaml.org,2002:float')]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}

    def construct_yaml_int(self, node):
        """Return a YAML 1.2 integer (decimal, ``0o`` octal or ``0x`` hexadecimal)."""
        text = self.construct_scalar(node)
        sign, digits = (-1, text[1:]) if text[0] == '-' else (1, text.lstrip('+'))
        base = {'0o': 8, '0x': 16}.get(digits[:2], 10)
        return sign * int(digits[2:] if base != 10 else digits, base)

    def construct_mapping(self, node, deep=False):
        """Return the mapping of ``node``; raise ConstructorError on a repeated key."""
        seen = {}
        for key_node, _ in node.value:
            if key_node.tag == 'tag:yaml.org,2002:merge':
                continue        # '<<' merges; its keys may be overridden
            key = self.construct_object(key_node, deep=True)
            try:
                first = seen.setdefault(key, key_node.start_mark)
            except TypeError:
                continue        # an unhashable key: the base class reports it
            if first is not key_node.start_mark:
                raise yaml.constructor.ConstructorError(
                    None, None, f'duplicate key {key!r} (first on line {first.line + 1})',
                    key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


StrictLoader.add_implicit_resolver('tag:yaml.org,2002:int', _YAML12_INT, list('-+0123456789'))
StrictLoader.add_implicit_resolver('tag:yaml.org,2002:float', _YAML12_FLOAT,
                                   list('-+.0123456789'))
StrictLoader.add_constructor('tag:yaml.org,2002:int', StrictLoader.construct_yaml_int)


def parse_yaml(stream):
    """Return the document of ``stream`` (str or file) read with :class:`StrictLoader`.

    Raises
    ------
    yaml.YAMLError
        On invalid YAML or a duplicate key; ``problem_mark`` holds the line.
    """
    return yaml.load(stream, Loader=StrictLoader)   # noqa: S506 - a SafeLoader subclass


def _yaml_error_text(exc):
    """Return a one-line description of a YAML error with its line and column."""
    mark = getattr(exc, 'problem_mark', None)
    problem = getattr(exc, 'problem', None) or str(exc)
    where = f'line {mark.line + 1}, column {mark.column + 1}: ' if mark is not None else ''
    return f'{where}{" ".join(problem.split())}'


def load_yaml_mapping(path, error=ConfigError):
    """Load ``path`` as a YAML mapping (YAML 1.2 numbers, no duplicate keys).

    The file is read every call; the parse of the last texts read is kept (a campaign's runs
    read the same configuration files: about 20 ms a parse) and a copy returned.

    Raises
    ------
    error
        If the file is missing or a directory, is not valid YAML (the message gives the line),
        repeats a key, or its top level is not a mapping.
    """
    path = os.fspath(path)
    try:
        with open(path, 'r', encoding='utf-8') as stream:
            text = stream.read()
        data = copy.deepcopy(_parsed(text))
    except FileNotFoundError:
        raise error(f'{path}: no such file') from None
    except IsADirectoryError:
        raise error(f'{path}: is a directory, expected a YAML file') from None
    except PermissionError:
        raise error(f'{path}: permission denied') from None
    except yaml.YAMLError as exc:
        raise error(f'{path}: not valid YAML: {_yaml_error_text(exc)}') from None
    except UnicodeDecodeError as exc:
        raise error(f'{path}: not a text file: {exc}') from None
    if not isinstance(data, dict):
        raise error(f'{path}: expected a mapping of keys at the top level, '
                    f'got {type(data).__name__}')
    return data


@functools.lru_cache(maxsize=32)
def _parsed(text):
    """Return :func:`parse_yaml` of ``text`` (kept: callers get a deep copy)."""
    return parse_yaml(text)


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
