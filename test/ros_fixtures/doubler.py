"""A real component for the node tests: doubles rotor commands, answers plan requests slowly.

Inputs: /quad/rotor_command (fast: publishes ``gain`` x the speeds on /quad/rotor_speeds,
same stamp) and /emergency/plan_request (slow: works ``plan_time`` [s], then answers on
/emergency/status with ``request_t``). Commands stamped in [100 s, 200 s) are not wanted
(``filtered_inputs``: the node passes them over unread). Ticks every ``tick_period`` [s]
with the phase 'alive' on /emergency/state. Parameters come from doubler.yaml
(:func:`declare_from_yaml`).
"""

import os
import time

from quad_emergency.core import signals, topics
from quad_emergency.core.fileio import ConfigError, Fields
from quad_emergency.ros.node import run_component_node
from quad_emergency.ros.params import declare_from_yaml

CONFIG = os.path.join(os.path.dirname(__file__), 'doubler.yaml')


class Doubler:
    """Double rotor commands (fast) and answer plan requests after ``plan_time`` (slow)."""

    name = 'doubler'
    inputs = (topics.ROTOR_COMMAND, topics.PLAN_REQUEST)
    outputs = (topics.ROTOR_SPEEDS, topics.STATUS, topics.STATE)
    slow_inputs = (topics.PLAN_REQUEST,)
    filtered_inputs = (topics.ROTOR_COMMAND,)

    def __init__(self, gain, plan_time, tick_period):
        self.gain, self.plan_time, self.period = gain, plan_time, tick_period

    def start(self, t):
        """Announce readiness on /emergency/status."""
        return [(topics.STATUS, signals.ComponentStatus(t, self.name, signals.OK, 'READY',
                                                        'doubler ready'))]

    def wants(self, topic, stamp):
        """Pass over commands stamped in [100 s, 200 s)."""
        return not 100.0 <= stamp < 200.0

    def handle(self, topic, sample, t):
        """Double a rotor command; answer a plan request after the work time."""
        if topic == topics.ROTOR_COMMAND:
            return [(topics.ROTOR_SPEEDS, signals.RotorSpeeds(sample.t,
                                                              self.gain * sample.speeds))]
        time.sleep(self.plan_time)   # the simulated planning work (not a synchronisation)
        return [(topics.STATUS, signals.ComponentStatus(
            t, self.name, signals.OK, 'PLANNED', 'planned', request_t=sample.t,
            values={'start': ','.join(repr(float(v)) for v in sample.start_w)}))]

    def tick(self, t):
        """Publish the heartbeat phase."""
        return [(topics.STATE, signals.GuidanceState(t, 'alive'))]


def make_doubler(node):
    """Build a :class:`Doubler` from the node's parameters (declared from doubler.yaml)."""
    values = declare_from_yaml(node, CONFIG)
    f = Fields(values, f'{node.get_name()} parameters', ConfigError)
    return Doubler(f.real('gain'), f.real('plan_time', nonnegative=True),
                   f.real('tick_period', positive=True))


def main(args=None):
    """Run the doubler node."""
    run_component_node(make_doubler, 'doubler', args)


if __name__ == '__main__':
    main()
