"""ComponentNode in a real child process (test/ros_fixtures/doubler.py), probed over DDS."""

import contextlib
import io
import math
import os

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerOptions

from quad_emergency.core import signals, topics
from quad_emergency.ros.convert import to_msg
from quad_emergency.ros.domain import reserve_domain_id
from quad_emergency.ros.node import DIAGNOSTICS, spin_until_shutdown
from quad_emergency.ros.probe import Probe
from quad_emergency.ros.processes import SIGINT_EXIT_CODES, ProcessGroup, python_node_argv

pytestmark = pytest.mark.ros
FIXTURES = os.path.dirname(os.path.abspath(__file__))
MODULE = 'ros_fixtures.doubler'


@contextlib.contextmanager
def doubler(**params):
    """Yield (group, probe) with a doubler node on a fresh domain, once it announced READY."""
    domain_id, lock = reserve_domain_id()
    with lock, ProcessGroup(domain_id, output=io.StringIO()) as group:
        group.start('doubler', python_node_argv(MODULE, 'doubler', params),
                    env={'PYTHONPATH': FIXTURES})
        with Probe(domain_id) as probe:
            probe.subscribe(DIAGNOSTICS, DiagnosticArray)
            probe.wait_for(topics.STATUS, lambda s: s.code == 'READY', timeout=15.0)
            probe.wait_for_subscribers(topics.ROTOR_COMMAND)
            probe.wait_for_subscribers(topics.PLAN_REQUEST)
            probe.wait_for_publishers(topics.ROTOR_SPEEDS)
            yield group, probe
            assert group.poll() == [], group.output('doubler')
        codes = group.stop()
    assert codes['doubler'] in SIGINT_EXIT_CODES, group.output('doubler')


def command(t, speeds=(100.0, -200.0, 300.0, -400.0)):
    return signals.RotorSpeeds(t, np.array(speeds))


def diagnostics_values(msg):
    return {kv.key: kv.value for kv in msg.status[0].values}


def test_doubles_and_serves_the_fast_input_while_a_slow_one_works():
    with doubler(gain=2) as (_group, probe):
        for k in (1, 2, 3):          # back to back: never more than one waits for the worker
            probe.publish(topics.PLAN_REQUEST, signals.PlanRequest(float(k), np.full(3, k)))
        probe.publish(topics.ROTOR_COMMAND, command(10.0))
        doubled = probe.wait_for(topics.ROTOR_SPEEDS, lambda s: s.t == 10.0)
        np.testing.assert_array_equal(doubled.speeds, [200.0, -400.0, 600.0, -800.0])
        last = probe.wait_for(topics.STATUS, lambda s: s.request_t == 3.0)
        assert last.values == {'start': '3.0,3.0,3.0'}
        planned = [s.request_t for s in probe.messages(topics.STATUS) if s.code == 'PLANNED']
        assert planned[-1] == 3.0 and len(planned) <= 2 and planned == sorted(planned)
        speeds_at = next(r.time for r in probe._received[topics.ROTOR_SPEEDS])
        first_plan_at = next(r.time for r in probe._received[topics.STATUS]
                             if r.sample.code == 'PLANNED')
        assert speeds_at < first_plan_at      # not queued behind the 0.3 s planning
        diag = probe.wait_for(DIAGNOSTICS, lambda m: diagnostics_values(m).get(
            'published /quad/rotor_speeds') == '1', raw=True)
        values = diagnostics_values(diag)     # a request the worker dropped is superseded
        assert int(values['received /emergency/plan_request']) == len(planned) + int(
            values.get('superseded /emergency/plan_request', 0))
        assert probe.wait_for(topics.STATE).phase == 'alive'   # the periodic tick


def test_bad_messages_are_rejected_counted_and_the_node_stays_alive():
    with doubler() as (group, probe):
        probe.publish(topics.ROTOR_COMMAND, command(1.0, (1.0, math.nan, 1.0, 1.0)))
        msg = to_msg(topics.ROTOR_COMMAND, command(2.0))
        msg.name[3] = 'rotor_9'
        probe.publish(topics.ROTOR_COMMAND, msg)
        diag = probe.wait_for(DIAGNOSTICS, lambda m: diagnostics_values(m).get(
            'rejected /quad/rotor_command') == '2', raw=True)
        assert diag.status[0].level == b'\x01'
        assert "name = ['rotor_9']: unknown joint name" in diagnostics_values(diag)[
            'last problem /quad/rotor_command']
        probe.publish(topics.ROTOR_COMMAND, command(3.0))
        probe.wait_for(topics.ROTOR_SPEEDS, lambda s: s.t == 3.0)
        assert probe.messages(topics.ROTOR_SPEEDS)[0].t == 3.0   # the bad ones not passed on
        warnings = [line for line in group.output('doubler') if 'rejected a message' in line]
        assert len(warnings) == 1 and '/quad/rotor_command' in warnings[0]   # throttled


def test_a_message_the_component_does_not_want_is_passed_over_by_its_stamp_unread():
    """Component.wants on the CDR stamp: skipped and counted, even a bad one; an unreadable
    stamp (a truncated message) still goes to the checks and is rejected."""
    with doubler() as (_group, probe):
        probe.publish(topics.ROTOR_COMMAND, command(150.0))
        probe.publish(topics.ROTOR_COMMAND, command(160.0, (1.0, math.nan, 1.0, 1.0)))
        probe.publish(topics.ROTOR_COMMAND, b'\x00\x01\x00\x00\x01')      # 1 byte of stamp
        probe.publish(topics.ROTOR_COMMAND, command(250.0))
        probe.wait_for(topics.ROTOR_SPEEDS, lambda s: s.t == 250.0)
        diag = probe.wait_for(DIAGNOSTICS, lambda m: diagnostics_values(m).get(
            'received /quad/rotor_command') == '1', raw=True)
        values = diagnostics_values(diag)
        assert values['skipped /quad/rotor_command'] == '2', values
        assert values['rejected /quad/rotor_command'] == '1', values
        assert 'truncated' in values['last problem /quad/rotor_command'], values
        assert [s.t for s in probe.messages(topics.ROTOR_SPEEDS)] == [250.0]


@pytest.mark.parametrize('params, message', [
    ({'gain': 'abc'}, "parameter 'gain': expected a number like 2.0, got 'abc'"),
    ({'gian': 2.0}, "unknown parameter(s) 'gian' (did you mean 'gain'?)"),
    ({'tick_period': -1.0}, 'tick_period: must be > 0'),
])
def test_a_bad_parameter_exits_2_with_one_line(params, message):
    domain_id, lock = reserve_domain_id()
    with lock, ProcessGroup(domain_id, output=io.StringIO()) as group:
        group.start('doubler', python_node_argv(MODULE, 'doubler', params),
                    env={'PYTHONPATH': FIXTURES})
        assert group.wait('doubler', timeout=15.0) == 2
        lines = group.output('doubler')
    assert len(lines) == 1 and lines[0].startswith('doubler: configuration error: '), lines
    assert message in lines[0]


class _ShutdownMidSpin(SingleThreadedExecutor):
    """An executor whose spin hits the shutdown race: the context is shut down after the
    ``ok()`` check, so building the wait set fails with RCLError (CI, 2026-12-15)."""

    def __init__(self, context, shut_down):
        super().__init__(context=context)
        self.shut_down = shut_down

    def spin(self):
        if self.shut_down:
            self.context.try_shutdown()
        with self.context.handle:
            _rclpy.WaitSet(0, 0, 0, 0, 0, 0, self.context.handle)
        raise RuntimeError('a real failure while the context is ok')


@pytest.mark.parametrize('shut_down', [True, False])
def test_spin_until_shutdown_ends_quietly_only_when_the_context_was_shut_down(shut_down):
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        executor = _ShutdownMidSpin(context, shut_down)
        if shut_down:
            spin_until_shutdown(executor)
        else:
            with pytest.raises(RuntimeError, match='real failure'):
                spin_until_shutdown(executor)
    finally:
        context.try_shutdown()
