"""Typed access to parameter mappings: every bad value is an error naming key and value."""

import math

import numpy as np
import pytest

from quad_emergency.core.fileio import ConfigError, Fields, to_jsonable


def test_fields_accept_and_reject():
    f = Fields({'n': 3, 'b': True, 'x': 2.5, 'v': [1, 2, 3], 's': 'ok', 'flag': 1,
                'half': 1.5, 'neg': -1}, 'file.yaml')
    assert f.integer('n', minimum=1) == 3 and f.boolean('b') is True
    assert f.real('x', positive=True) == 2.5 and f.vector('v', 3) == (1.0, 2.0, 3.0)
    assert f.text('s') == 'ok'
    for call, match in [(lambda: f.boolean('flag'), "file.yaml: flag: expected true or false"),
                        (lambda: f.integer('half'), 'half: expected an integer, got float'),
                        (lambda: f.integer('b'), 'b: expected an integer, got bool'),
                        (lambda: f.integer('neg', minimum=0), 'neg: expected an integer >= 0'),
                        (lambda: f.real('s'), "s: expected a number, got str 'ok'"),
                        (lambda: f.vector('v', 2), 'v: expected 2 numbers')]:
        with pytest.raises(ConfigError, match=match):
            call()


def test_to_jsonable_converts_numpy_and_non_finite():
    out = to_jsonable({'a': np.float64(1.5), 'b': np.array([1, 2]), 'c': math.nan,
                       'd': (np.bool_(True), np.int64(4)), 'e': math.inf})
    assert out == {'a': 1.5, 'b': [1, 2], 'c': None, 'd': [True, 4], 'e': None}
    assert type(out['d'][1]) is int


def test_a_yaml_file_is_read_anew_each_time_and_its_parse_is_a_copy(tmp_path):
    from quad_emergency.core.fileio import load_yaml_mapping
    path = tmp_path / 'p.yaml'
    path.write_text('a: [1, 2]\nb: 3\n')
    first = load_yaml_mapping(path)
    first['a'].append(99)                        # a caller's change stays with the caller
    assert load_yaml_mapping(path) == {'a': [1, 2], 'b': 3}
    path.write_text('a: [1, 2]\nb: 4\n')         # the same size, written at once: new text
    assert load_yaml_mapping(path)['b'] == 4
    path.write_text('a: [1, 2\n')
    with pytest.raises(ConfigError, match='not valid YAML: line 2'):
        load_yaml_mapping(path)
