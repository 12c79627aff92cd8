"""Parameters declared from the core YAML files (quad_emergency.ros.params), on real nodes."""

import contextlib
import os

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from quad_emergency.core.mission import mission_config_from_mapping
from quad_emergency.core.fileio import load_yaml_mapping
from quad_emergency.ros import params
from quad_emergency.ros.domain import reserve_domain_id

CONFIG = os.path.join(os.path.dirname(__file__), '..', 'config')
MISSION = os.path.join(CONFIG, 'mission.yaml')


@contextlib.contextmanager
def node_with_args(*ros_args):
    """Yield a node on its own context, started with ``--ros-args *ros_args``."""
    domain_id, lock = reserve_domain_id()
    context = Context()
    rclpy.init(args=['--ros-args', *ros_args], context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    node = Node('mission', context=context)
    try:
        yield node
    finally:
        node.destroy_node()
        context.try_shutdown()
        lock.release()


def test_defaults_descriptions_and_units_come_from_the_yaml():
    with node_with_args() as node:
        values = params.declare_from_yaml(node, MISSION)
        assert values == load_yaml_mapping(MISSION)
        mission_config_from_mapping(values)
        d = node.describe_parameter('hold_min')
        assert d.description == 'hold after the failure is declared, before planning'
        assert d.additional_constraints == 'unit: s' and d.read_only
        assert node.describe_parameter('path_acceleration').additional_constraints == \
            'unit: m/s^2'
        assert node.describe_parameter('spin_fraction').additional_constraints == 'unit: -'
        assert node.describe_parameter('planner').additional_constraints == ''


def test_nested_keys_are_dotted_and_lists_typed_arrays():
    with node_with_args() as node:
        values = params.declare_from_yaml(node, os.path.join(CONFIG, 'controller.yaml'), 'ctl')
        assert list(node.get_parameter('ctl.nominal.position_gain').value) == [4.0, 4.0, 6.0]
        assert list(node.get_parameter('ctl.precompute_failures').value) == [1, 2, 3, 4]
        assert values['fault_tolerant']['presets']['paper']['thrust_lag'] is False
        assert node.describe_parameter('ctl.nominal.min_thrust').additional_constraints == \
            'unit: N'


def test_overrides_apply_and_an_integer_widens_to_a_double(tmp_path):
    file = tmp_path / 'p.yaml'
    file.write_text('mission:\n  ros__parameters:\n    margin: 12\n    planner: bitstar\n')
    with node_with_args('--params-file', str(file), '-p', 'hold_min:=4.5') as node:
        values = params.declare_from_yaml(node, MISSION)
        params.reject_unknown_parameters(node)
        assert (values['hold_min'], values['margin'], values['planner']) == (4.5, 12.0,
                                                                             'bitstar')
        assert isinstance(values['margin'], float)


@pytest.mark.parametrize('override, match', [
    ('hold_min:=abc', r"parameter 'hold_min': expected a number like 3.0, got 'abc'"),
    ('planner_seed:=1.5', r"parameter 'planner_seed': expected an integer like 0, got 1.5"),
])
def test_a_wrong_type_is_one_clear_error(override, match):
    with node_with_args('-p', override) as node:
        with pytest.raises(params.ParameterError, match=match):
            params.declare_from_yaml(node, MISSION)


def test_an_out_of_range_value_is_rejected():
    with node_with_args('-p', 'spin_fraction:=1.5') as node:
        with pytest.raises(params.ParameterError, match=r"'spin_fraction': must be in \[0, 1\]"):
            params.declare_from_yaml(node, MISSION, ranges={'spin_fraction': (0.0, 1.0)})


def test_an_unknown_parameter_is_rejected_naming_it(tmp_path):
    file = tmp_path / 'p.yaml'
    file.write_text('mission:\n  ros__parameters:\n    hold_mn: 4.0\n'
                    'other_node:\n  ros__parameters:\n    anything: 1\n')
    with node_with_args('--params-file', str(file)) as node:
        params.declare_from_yaml(node, MISSION)
        with pytest.raises(params.ParameterError,
                           match=r"unknown parameter\(s\) 'hold_mn' \(did you mean 'hold_min'"):
            params.reject_unknown_parameters(node)


def test_exit_on_config_error_prints_one_line_and_exits_2(capsys):
    with pytest.raises(SystemExit) as info:
        params.exit_on_config_error('mission', params.ParameterError('bad\nvalue'))
    assert info.value.code == 2
    assert capsys.readouterr().err == 'mission: configuration error: bad value\n'


def test_graph_nodes_name_other_contract_nodes_and_give_each_its_peers():
    from quad_emergency.core import topics
    from quad_emergency.ros.node import parse_graph_nodes
    from quad_emergency.ros.params import ParameterError
    others = tuple(n for n in topics.NODES if n != topics.SIMULATOR)
    assert parse_graph_nodes(','.join(others), topics.SIMULATOR) == others
    assert parse_graph_nodes('', topics.GUIDANCE) == ()
    with pytest.raises(ParameterError, match="'graph_nodes': unknown node.*planner_x"):
        parse_graph_nodes('fault_detector, planner_x', topics.SIMULATOR)
    with pytest.raises(ParameterError, match='unknown node.*simulator'):
        parse_graph_nodes('simulator', topics.SIMULATOR)             # itself
    inputs, outputs = topics.peers(topics.GUIDANCE, topics.NODES)
    assert outputs[topics.PLAN_REQUEST] == 2            # guidance -> selector, planner
    assert inputs[topics.STATUS] == 2                   # selector, planner -> guidance
    assert topics.STATE not in outputs                  # nobody in the graph subscribes
    inputs, outputs = topics.peers(topics.PLANNER, (topics.SIMULATOR, topics.PLANNER))
    assert topics.PATH not in outputs and topics.PLAN_REQUEST not in inputs
    assert topics.peers(topics.DETECTOR, ()) == ({}, {})
