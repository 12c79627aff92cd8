"""The graph components' own rules that only show over DDS (re-sent samples)."""

import numpy as np

import pytest

from quad_emergency.core.components import ControllerComponent, DetectorComponent
from quad_emergency.core.graph import BusError, Component, InProcessBus
from quad_emergency.core.control.supervisor import FlightController
from quad_emergency.core.detection import RotorFailureDetector
from quad_emergency.core.signals import OdometrySample, RotorSpeeds
from quad_emergency.core.topics import ODOM, ROTOR_COMMAND, ROTOR_SPEEDS
from quad_emergency.core.trim import nominal_hover_speeds
from quad_emergency.core.vehicle import load_vehicle


def hover_odometry(t):
    return OdometrySample(t, np.array([0.0, 0.0, 10.0]), np.zeros(3),
                          np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3))


def test_the_controller_answers_a_re_sent_odometry_with_the_same_command_again():
    """A lockstep vehicle re-sends the odometry when no command came (the command was lost
    before its reader matched): the controller must answer again, once per re-send, with the
    command it computed, and nothing for a newer sample inside the same control period."""
    vehicle = load_vehicle()
    comp = ControllerComponent(FlightController(vehicle), vehicle)
    [(topic, first)] = comp.handle(ODOM, hover_odometry(0.0), 0.0)
    assert topic == ROTOR_COMMAND and first.t == 0.0
    [(topic, again)] = comp.handle(ODOM, hover_odometry(0.0), 0.0)       # re-sent
    assert topic == ROTOR_COMMAND and again is first
    assert comp.handle(ODOM, hover_odometry(0.001), 0.001) == []           # mid-period
    [(_, second)] = comp.handle(ODOM, hover_odometry(0.002), 0.002)        # next tick
    assert second.t == 0.002


def test_the_esc_telemetry_a_controller_fuses_does_not_depend_on_the_arrival_order():
    """Over DDS the telemetry of a period comes in the burst of the odometry it goes with, in
    no fixed order, and the node passes over what ``wants`` refuses; on the bus it comes
    first, every sample. The commands are the same to the last bit."""
    vehicle = load_vehicle()
    w0 = np.array(nominal_hover_speeds(vehicle))
    rng = np.random.default_rng(4)

    def esc(t):
        return RotorSpeeds(t, w0 * (1.0 + 0.02 * np.sin(40.0 * t)) + rng.normal(0.0, 2.0, 4))

    samples = [esc(1e-3 * k) for k in range(200)]
    commands = {}
    for order in ('bus', 'odometry first'):
        fc = FlightController(vehicle, {'precompute_failures': []})
        fc.set_rotor_speeds(0.0, w0)
        fc.declare_failure((4,), 0.0)           # the law whose lag states use the estimate
        comp = ControllerComponent(fc, vehicle)
        out, skipped = [], 0
        for k in range(0, 200, 2):            # 500 Hz ticks, 1 kHz telemetry
            t = 1e-3 * k
            burst = samples[max(0, k - 1):k + 1]
            if order == 'bus':
                for s in burst:
                    comp.handle(ROTOR_SPEEDS, s, t)
                out += comp.handle(ODOM, hover_odometry(t), t)
            else:
                out += comp.handle(ODOM, hover_odometry(t), t)
                for s in burst:
                    if comp.wants(ROTOR_SPEEDS, s.t):
                        comp.handle(ROTOR_SPEEDS, s, t)
                    else:
                        skipped += 1
        commands[order] = np.array([c.speeds for _, c in out])
        assert fc.motor.fused_t == pytest.approx(0.196)    # one period before the last tick
    assert skipped == 99                                     # every odd millisecond but 1 ms
    assert np.array_equal(commands['bus'], commands['odometry first'])
    assert np.ptp(commands['bus'], axis=0).max() > 1.0      # the telemetry moved the law


def test_the_detector_takes_a_command_sent_again_without_a_rejection():
    """The controller's answer to a re-sent odometry reaches the detector twice: no warning."""
    vehicle = load_vehicle()
    comp = DetectorComponent(RotorFailureDetector(vehicle))
    cmd = RotorSpeeds(0.0, np.array(nominal_hover_speeds(vehicle)))
    comp.handle(ROTOR_COMMAND, cmd, 0.0)
    comp.handle(ROTOR_COMMAND, RotorSpeeds(0.0, cmd.speeds.copy()), 0.0)   # re-sent
    assert sum(comp.detector.rejected.values()) == 0, comp.detector.rejected


class _Clock(Component):
    """Publishes one odometry sample per step, 1 ms apart."""

    name = 'clock'
    outputs = (ODOM,)
    dt = 0.001

    def __init__(self):
        self.t = 0.0

    def step(self):
        self.t += self.dt
        return [(ODOM, hover_odometry(self.t))]


class _EveryThird(Component):
    """Wants one odometry sample in three (by stamp) and keeps what it is handed."""

    name = 'third'
    inputs = (ODOM,)
    filtered_inputs = (ODOM,)

    def __init__(self):
        self.seen, self.asked = [], []

    def wants(self, topic_name, stamp):
        self.asked.append(stamp)
        return round(stamp * 1000) % 3 == 0

    def handle(self, topic_name, sample, t):
        self.seen.append(sample.t)
        return []


class _All(Component):
    name = 'all'
    inputs = (ODOM,)

    def __init__(self):
        self.seen = []

    def handle(self, topic_name, sample, t):
        self.seen.append(sample.t)
        return []


def test_the_bus_hands_a_filtered_input_only_the_samples_its_component_wants():
    third, every = _EveryThird(), _All()
    bus = InProcessBus([_Clock(), third, every])
    bus.run(until=0.010)
    assert [round(t * 1000) for t in third.seen] == [3, 6, 9]
    assert len(third.asked) == len(every.seen) == 10          # asked of each, all to the other
    assert bus.counts[ODOM] == 10


def test_a_filtered_input_that_is_not_an_input_is_refused_by_name():
    class Stray(_EveryThird):
        inputs = ()

    with pytest.raises(BusError, match=r"third: filtered_inputs \['/quad/odom'\] are not inputs"):
        InProcessBus([_Clock(), Stray()])
