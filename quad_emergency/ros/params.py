"""Declare ROS parameters from the core YAML files, which stay the single source of defaults.

:func:`declare_from_yaml` reads a shipped file such as ``config/mission.yaml``::

    hold_min: 3.0            # s, hold after the failure is declared, before planning

and declares ``hold_min`` (DOUBLE, default 3.0) with ``ParameterDescriptor(description='hold
after the failure ...', additional_constraints='unit: s')``; nested mappings become dotted
names (``nominal.position_gain``), lists typed arrays. It returns the current values (the
defaults after ``--params-file`` / ``-p`` overrides) as the nested mapping the core's
``*_from_mapping`` validators take, so range checks stay in the core.

Types are checked at declaration: an override of the wrong type (``-p hold_min:=abc``) is one
:class:`ParameterError` naming the parameter, the expected type and the value; an integer
given for a double (``-p hold_min:=4``, a YAML ``4``) is accepted as 4.0. rclpy itself keeps
overrides for names no one declares silently (``allow_undeclared_parameters=False`` only
refuses *setting* them later); :func:`reject_unknown_parameters` makes them an error, so a
misspelt key in a params file does not go unnoticed.
"""

from dataclasses import dataclass
import difflib
import re
import sys

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter

from ..core.fileio import ConfigError, load_yaml_mapping

#: A unit as the config comments write them: '-', 's', 'm/s^2', '1/s^3', 'kg m^2', 'N m s'.
_UNIT = re.compile(r'^(-|(1|kg|m|s|N|rad|Hz|J|W|V|Ah|A|h|deg)(\^-?\d+)?'
                   r'([ /](kg|m|s|N|rad|Hz|J|W|V|Ah|A|h|deg)(\^-?\d+)?)*)$')
#: A mapping line ``<indent>key: value   # comment`` of a block-style YAML file.
_LINE = re.compile(r'^(?P<indent> *)(?P<key>[A-Za-z_][\w.-]*):(?P<rest>.*)$')

_TYPE_NAMES = {
    Parameter.Type.BOOL: 'a boolean', Parameter.Type.INTEGER: 'an integer',
    Parameter.Type.DOUBLE: 'a number', Parameter.Type.STRING: 'a string',
    Parameter.Type.BOOL_ARRAY: 'a list of booleans',
    Parameter.Type.INTEGER_ARRAY: 'a list of integers',
    Parameter.Type.DOUBLE_ARRAY: 'a list of numbers',
    Parameter.Type.STRING_ARRAY: 'a list of strings',
}
#: Override types accepted for a declared type (an integer where a double is expected).
_WIDENING = {
    Parameter.Type.DOUBLE: (Parameter.Type.INTEGER, float),
    Parameter.Type.DOUBLE_ARRAY: (Parameter.Type.INTEGER_ARRAY, lambda v: [float(x) for x in v]),
}


class ParameterError(ConfigError):
    """A node parameter is unknown or has a bad type or value; the message names it."""


@dataclass(frozen=True)
class YamlParameter:
    """One leaf of a parameter file: dotted name, default, unit and description."""

    name: str
    default: object
    unit: str = ''
    description: str = ''


def split_comment(comment):
    """Return (unit, description) of a config comment like 's, hold after the failure'."""
    comment = comment.strip()
    for separator in (',', ' '):        # 's, hold after ...' or 'N per rotor'
        head, _sep, tail = comment.partition(separator)
        if _UNIT.match(head.strip()):
            return head.strip(), tail.strip()
    return '', comment


def _comments(path):
    """Return {dotted key: trailing comment} of a block-style YAML file."""
    with open(path, 'r', encoding='utf-8') as stream:
        lines = stream.read().splitlines()
    stack, out = [], {}                  # stack of (indent, key)
    for line in lines:
        match = _LINE.match(line)
        if not match:
            continue
        indent = len(match['indent'])
        while stack and stack[-1][0] >= indent:
            stack.pop()
        stack.append((indent, match['key']))
        _value, hash_, comment = match['rest'].partition(' #')
        if hash_:
            out['.'.join(k for _, k in stack)] = comment.strip()
    return out


def read_yaml_parameters(yaml_path):
    """Return the :class:`YamlParameter` leaves of a config file, in file order.

    Raises
    ------
    ParameterError
        If the file cannot be read, or a value cannot be a ROS parameter (null, an empty or
        mixed list).
    """
    data = load_yaml_mapping(yaml_path, ParameterError)
    comments = _comments(yaml_path)
    leaves = []

    def walk(mapping, prefix):
        for key, value in mapping.items():
            name = f'{prefix}{key}'
            if isinstance(value, dict):
                walk(value, f'{name}.')
                continue
            _parameter_type(value, f'{yaml_path}: {name}')
            unit, description = split_comment(comments.get(name, ''))
            leaves.append(YamlParameter(name, value, unit, description))

    walk(data, '')
    return leaves


def _parameter_type(value, where):
    """Return the Parameter.Type of a YAML value (ints in a list of numbers make doubles)."""
    if isinstance(value, bool):
        return Parameter.Type.BOOL
    if isinstance(value, int):
        return Parameter.Type.INTEGER
    if isinstance(value, float):
        return Parameter.Type.DOUBLE
    if isinstance(value, str):
        return Parameter.Type.STRING
    if isinstance(value, list) and value:
        if all(isinstance(v, bool) for v in value):
            return Parameter.Type.BOOL_ARRAY
        if all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            return Parameter.Type.INTEGER_ARRAY
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            return Parameter.Type.DOUBLE_ARRAY
        if all(isinstance(v, str) for v in value):
            return Parameter.Type.STRING_ARRAY
    raise ParameterError(f'{where}: {value!r} cannot be a ROS parameter (expected a number, '
                         'boolean, string or a non-empty list of one of them)')


def _plain(value):
    """Return a parameter value as plain Python (arrays as lists)."""
    return value if isinstance(value, (bool, int, float, str)) else list(value)


def declare_checked(node, name, default, unit='', description='', value_range=None,
                    read_only=True):
    """Declare parameter ``name`` with the type of ``default``; return its current value.

    Parameters
    ----------
    node : rclpy.node.Node
    name : str
        Full (dotted) parameter name.
    default : bool, int, float, str or non-empty list
        Default; its type is the parameter's type (an integer override of a double widens).
    unit, description : str
        Stated in the ParameterDescriptor (``additional_constraints='unit: ...'``).
    value_range : (float, float), optional
        Closed bounds of a DOUBLE parameter (a FloatingPointRange).
    read_only : bool
        The components read their configuration once; a later ``set`` would do nothing.

    Raises
    ------
    ParameterError
        If the override has the wrong type or is out of ``value_range``.
    """
    kind = _parameter_type(default, name)
    value = [float(v) for v in default] if kind == Parameter.Type.DOUBLE_ARRAY else default
    override = node._parameter_overrides.get(name)   # rclpy has no public accessor (Jazzy)
    if override is not None:
        widen_from, widen = _WIDENING.get(kind, (None, None))
        if override.type_ == kind:
            value = _plain(override.value)
        elif override.type_ == widen_from:
            value = widen(override.value)
        else:
            raise ParameterError(f"parameter '{name}': expected {_TYPE_NAMES[kind]} like "
                                 f'{default!r}, got {_plain(override.value)!r}')
    descriptor = ParameterDescriptor(name=name, type=kind.value, description=description,
                                     additional_constraints=f'unit: {unit}' if unit else '',
                                     read_only=read_only)
    if value_range is not None:
        low, high = (float(v) for v in value_range)
        descriptor.floating_point_range = [FloatingPointRange(from_value=low, to_value=high)]
        if not (isinstance(value, float) and low <= value <= high):
            raise ParameterError(f"parameter '{name}': must be in [{low:g}, {high:g}]"
                                 f'{" " + unit if unit else ""}, got {value!r}')
    try:
        return _plain(node.declare_parameter(name, value, descriptor,
                                             ignore_override=True).value)
    except ParameterException as exc:
        raise ParameterError(f"parameter '{name}': {exc}") from None


def declare_from_yaml(node, yaml_path, prefix='', ranges=None, read_only=True):
    """Declare every key of a core config file as a parameter; return the current values.

    Parameters
    ----------
    node : rclpy.node.Node
    yaml_path : str or path
        A core config file (e.g. config/mission.yaml); its inline comments
        ``# unit, description`` become the descriptors.
    prefix : str
        Prepended to every name with a dot (``prefix='landing'`` declares ``landing.a``).
    ranges : dict, optional
        ``{name: (low, high)}`` bounds of DOUBLE parameters (names without the prefix).
    read_only : bool
        See :func:`declare_checked`.

    Returns
    -------
    dict
        The values as a nested mapping like the file's (without the prefix), ready for the
        core's ``*_from_mapping`` validators.

    Raises
    ------
    ParameterError
        On an unreadable file, a value that cannot be a parameter, a wrong-type override.
    """
    ranges = dict(ranges or {})
    base = f'{prefix}.' if prefix else ''
    values = {}
    for leaf in read_yaml_parameters(yaml_path):
        value = declare_checked(node, base + leaf.name, leaf.default, leaf.unit,
                                leaf.description, ranges.pop(leaf.name, None), read_only)
        *parents, last = leaf.name.split('.')
        target = values
        for key in parents:
            target = target.setdefault(key, {})
        target[last] = value
    if ranges:
        raise ParameterError(f'{yaml_path}: ranges given for unknown key(s) {sorted(ranges)}')
    return values


def reject_unknown_parameters(node):
    """Raise :class:`ParameterError` if an override names a parameter nobody declared.

    Call it after every declaration (``run_component_node`` does, after the factory).
    """
    unknown = sorted(n for n in node._parameter_overrides if not node.has_parameter(n))
    if unknown:
        known = list(node._parameters)
        hints = []
        for name in unknown:
            close = difflib.get_close_matches(name, known, n=1)
            hints.append(f"'{name}'" + (f" (did you mean '{close[0]}'?)" if close else ''))
        raise ParameterError(f'node {node.get_name()!r}: unknown parameter(s) '
                             f'{", ".join(hints)}')


def exit_on_config_error(node_name, exc):
    """Print one line ``<node>: configuration error: <exc>`` on stderr and exit with code 2.

    Raises
    ------
    SystemExit
        Always (code 2, the usage-error convention), so ``finally`` blocks still clean up.
    """
    text = ' '.join(str(exc).split())
    print(f'{node_name}: configuration error: {text}', file=sys.stderr, flush=True)
    raise SystemExit(2)


__all__ = ['ParameterError', 'YamlParameter', 'declare_checked', 'declare_from_yaml',
           'exit_on_config_error', 'read_yaml_parameters', 'reject_unknown_parameters',
           'split_comment']
