"""``simulator``: the vehicle. Owns time (/clock), steps the physics, publishes the sensors.

The node wraps :class:`~quad_emergency.core.components.SimulatorComponent` (the same object the
in-process bus steps) with its own loop instead of a timer, in one of two modes:

``lockstep`` (default)
    The simulator advances one control period (``control_period``, from config/controller.yaml
    ``rate_hz``) only once the rotor command stamped for that period has arrived and the fault
    detector's heartbeat (/emergency/fault, every 25 ms of sample time) is at most
    ``max_detector_lag`` (45 ms: fewer IMU samples than the detector's queue of 50) behind
    (from its first heartbeat on: a detector still starting holds t = 0), so a run does not
    depend on the machine's speed and the detector never loses an IMU sample; spot selection
    and planning run meanwhile in their own nodes (their latency costs simulated time). The
    odometry of a period is published first (the controller waits for it); a lost one is
    re-sent after ``resend_after`` of wall time, with the latest IMU sample and ESC telemetry
    while the detector is behind (a restarted detector reports its heartbeat from the first
    sample it gets).
``real_time``
    The simulator follows the wall clock and steps with whatever command has arrived; a period
    whose command is older than the period is a deadline miss (counted, with the command's
    age and the odometry -> command round trip, in the ``stats_file`` JSON).

Before the first step it waits (``graph_timeout``) until every contract subscriber of its
sensor topics and a publisher of /quad/rotor_command are matched and, with ``graph_nodes``,
until its own endpoints with those nodes are matched and each of them has reported on
/diagnostics that its are (``wired: yes``, :class:`~quad_emergency.ros.node.Wiring`); then
it holds t = 0 (re-sending the first samples) until the first command arrives. The
scenario: start in 4-rotor hover at ``start``, ``failed_rotors`` (e.g. '4' or '2,4'; '' for
none) stop at ``failure_time``.
After touchdown it keeps stepping for ``linger`` seconds, then idles until shut down.
"""

import json
import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from ...core.components import DETECTOR_HEARTBEAT, Every, SimulatorComponent
from ...core.fileio import ConfigError
from ...core.scenario import Scenario, initial_state
from ...core.sim import Simulator, sim_config_from_mapping
from ...core.topics import (BY_NAME, CLOCK, DETECTOR, DIAGNOSTICS, FAULT, ODOM, ROTOR_COMMAND,
                            SIMULATOR, TOUCHDOWN, TRUTH)
from .. import convert
from ..executor import DrainingExecutor
from ..node import (CONFIG_ERRORS, InputGuard, Wiring, declare_frames, finish_node_process,
                    init_node_process, spin_until_shutdown)
from ..params import (ParameterError, declare_checked, declare_from_yaml, exit_on_config_error,
                      read_yaml_parameters, reject_unknown_parameters)
from ..qos import profile
from . import config_path, vehicle_from_params

MODES = ('lockstep', 'real_time')
#: [s] default of ``max_detector_lag``: a heartbeat period and 20 ms (10 periods) more, so the
#: IMU samples the detector may have queued (45 at 1 kHz) stay within its queue (50 deep).
MAX_DETECTOR_LAG = DETECTOR_HEARTBEAT + 0.02
_EPS_T = 1e-9


def parse_rotors(text, name='failed_rotors'):
    """Return the rotors of a parameter like '4' or '2,4' ('' for none) as a tuple of ints.

    Raises
    ------
    ParameterError
        If an entry is not an integer (the scenario checks the numbers themselves).
    """
    parts = [p for p in str(text).replace(' ', ',').split(',') if p]
    try:
        return tuple(int(p) for p in parts)
    except ValueError:
        raise ParameterError(f"parameter '{name}': expected rotor numbers like '4' or '2,4', "
                             f'got {text!r}') from None


def _control_rate():
    """Return config/controller.yaml's ``rate_hz`` (the default control period's source)."""
    for leaf in read_yaml_parameters(config_path('controller.yaml')):
        if leaf.name == 'rate_hz':
            return float(leaf.default)
    raise ConfigError('config/controller.yaml has no rate_hz')


class SimulatorNode(Node):
    """The simulator node (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__(SIMULATOR, **kwargs)
        try:
            self._configure()
        except BaseException:
            self.destroy_node()
            raise
        self.guard.start()
        self._executor = None                   # the one thread's executor (run)
        self._command = None                    # the newest RotorSpeeds
        self._command_wall = None               # wall time it arrived [s]
        self._outputs = {name: self.create_publisher(convert.converter(name).msg_type,
                                                     name, profile(name))
                         for name in self.component.outputs}
        self._clock_pub = self.create_publisher(Clock, CLOCK, profile(CLOCK))
        command_sub = self.create_subscription(
            convert.converter(ROTOR_COMMAND).msg_type, ROTOR_COMMAND, self._receive,
            profile(ROTOR_COMMAND), raw=convert.takes_raw(ROTOR_COMMAND))
        self._detector_t = None                 # stamp of the detector's newest status
        subscriptions = {ROTOR_COMMAND: command_sub}
        if self.mode == 'lockstep' and self.max_detector_lag > 0.0:
            subscriptions[FAULT] = self.create_subscription(
                convert.converter(FAULT).msg_type, FAULT, self._detector_status, profile(FAULT),
                raw=convert.takes_raw(FAULT))
            if DETECTOR in self.wiring.graph_nodes:   # pacing only: not a contract subscriber
                self.wiring.inputs[FAULT] = 1
        self.wiring.watch(subscriptions, {})   # its outputs: wait_for_graph's own count
        self._wired = set()                     # graph nodes that reported 'wired: yes'
        self._reports = None
        if self.wiring.graph_nodes:
            self._reports = self.create_subscription(DiagnosticArray, DIAGNOSTICS,
                                                     self._node_report, profile(DIAGNOSTICS))
        self.stats = {'mode': self.mode, 'periods': 0, 'deadline_misses': 0, 'resends': 0,
                      'round_trip_ms': [], 'command_age_ms': [], 'step_wall_ms': []}

    def _configure(self):
        self.frames = declare_frames(self)
        self.guard = InputGuard(self, self.frames)
        vehicle = vehicle_from_params(self)
        where = f'{self.get_name()} parameters'
        cfg = sim_config_from_mapping(declare_from_yaml(self, config_path('sim.yaml')), where)
        start = declare_checked(self, 'start', [0.0, 0.0, 10.0], 'm',
                                'hover position at t = 0, world ENU')
        rotors = parse_rotors(declare_checked(self, 'failed_rotors', '', description=(
            "rotors that fail, '4' or '2,4' ('' for none)")))
        failure_time = declare_checked(self, 'failure_time', 2.0, 's', 'time of the failure')
        self.mode = declare_checked(self, 'mode', 'lockstep',
                                    description='lockstep or real_time')
        if self.mode not in MODES:
            raise ParameterError(f"parameter 'mode': expected one of {', '.join(MODES)}, "
                                 f'got {self.mode!r}')
        self.period = declare_checked(self, 'control_period', 1.0 / _control_rate(), 's',
                                      'period the simulator advances by per command '
                                      '(default 1 / rate_hz of config/controller.yaml)',
                                      (1e-4, 0.1))
        truth = declare_checked(self, 'truth_period', 0.01, 's', 'between /sim/truth samples',
                                (1e-4, 10.0))
        self._clock_tick = Every(declare_checked(
            self, 'clock_period', 0.05, 's', 'between /clock messages (the nodes take their '
            'control times from the sample stamps; /clock serves their timers and logs)',
            (1e-4, 1.0)))
        battery = declare_checked(self, 'battery_period', 0.1, 's',
                                  'between /quad/battery samples', (1e-3, 10.0))
        self.duration = declare_checked(self, 'duration', 0.0, 's',
                                        'stop stepping after this simulated time (0: never)',
                                        (0.0, 1e6))
        self.linger = declare_checked(self, 'linger', 1.0, 's',
                                      'simulated time to go on after touchdown', (0.0, 60.0))
        self.graph_timeout = declare_checked(self, 'graph_timeout', 120.0, 's',
                                             'wall time to wait for the other nodes',
                                             (0.0, 3600.0))
        self.resend_after = declare_checked(self, 'resend_after', 0.05, 's',
                                            'lockstep: wall time before re-sending samples',
                                            (1e-3, 10.0))
        self.max_detector_lag = declare_checked(
            self, 'max_detector_lag', MAX_DETECTOR_LAG, 's', 'lockstep: wait while the fault '
            'detector\'s heartbeat is older than this (0: do not wait for it)', (0.0, 10.0))
        self.stall_timeout = declare_checked(self, 'stall_timeout', 30.0, 's',
                                             'lockstep: wall time without a command that ends '
                                             'the run (before the first command and detector '
                                             'heartbeat: graph_timeout)', (0.1, 3600.0))
        self.wiring = Wiring(self, SIMULATOR)     # graph_nodes: t = 0 holds until all wired
        self.truth_subscribers = declare_checked(self, 'truth_subscribers', 0,
                                                 description='recorders of /sim/truth to wait '
                                                             'for before the first step')
        self.stats_file = declare_checked(self, 'stats_file', '',
                                          description='write timing statistics (JSON) here '
                                                      'at exit')
        reject_unknown_parameters(self)
        scenario = Scenario(name=self.get_name(), start=tuple(start), failed_rotor=rotors,
                            failure_time=failure_time,
                            duration=max(self.duration, failure_time + 1.0))
        state, _, _ = initial_state(scenario, vehicle)
        sim = Simulator(vehicle, cfg, state)
        if rotors:
            sim.schedule_failure(rotors, failure_time)
        ratio = self.period / cfg.dt
        self.steps = int(round(ratio))
        if abs(ratio - self.steps) > 1e-6 or self.steps < 1:
            raise ParameterError(f"parameter 'control_period': {self.period} s is not a whole "
                                 f'number of simulator steps of {cfg.dt} s')
        self.component = SimulatorComponent(sim, odometry_period=self.period,
                                            battery_period=battery, truth_period=truth)

    # -- messages -----------------------------------------------------------------------------
    def _receive(self, msg):
        sample = self.guard.accept(ROTOR_COMMAND, msg, self.component.t, clock_runs=True)
        if sample is None:
            return
        self._command = sample
        self._command_wall = time.perf_counter()

    def _detector_status(self, msg):
        sample = self.guard.accept(FAULT, msg, self.component.t, clock_runs=True)
        if sample is None:
            return
        self._detector_t = sample.t

    def _detector_behind(self, t):
        """Lockstep with a detector to wait for: True until its heartbeat reaches t - lag.

        Also before its first heartbeat: a detector still starting (loading its compiled
        kernels) would otherwise miss the samples sent meanwhile, possibly the failure.
        """
        if not self.max_detector_lag or self.mode != 'lockstep':
            return False
        return self._detector_t is None or self._detector_t < t - self.max_detector_lag

    def _publish(self, outputs):
        published = self.guard.counters.published
        for name, sample in outputs:
            self._outputs[name].publish(convert.encode(name, sample, self.frames,
                                                       self.component.t))
            self.guard.counters.add(published, name)

    def _publish_clock(self, t):
        self._clock_pub.publish(convert.clock_to_wire(t))

    # -- the loop -------------------------------------------------------------------------------
    def _wait(self, timeout):
        """Handle what arrives for up to ``timeout`` [s] of wall time (returns on a message)."""
        self._executor.spin_once(timeout_sec=max(0.0, timeout))

    def wait_for_graph(self):
        """Wait until the contract's subscribers of the sensors and a commander are matched.

        With ``graph_nodes``, also until the simulator's endpoints with them are matched and
        every one of them reported ``wired: yes`` (:class:`~quad_emergency.ros.node.Wiring`):
        a pair of other nodes (the detector's declaration and the guidance, say) may take a
        second or more to match after both are in the graph, and a failure early in the
        flight was then heard that much later. The /diagnostics subscription ends here.
        """
        need = {name: len(BY_NAME[name].subscribers) for name in self.component.outputs}
        need[TRUTH] = self.truth_subscribers
        deadline = time.monotonic() + self.graph_timeout
        while True:
            missing = [f'{name} ({self._outputs[name].get_subscription_count()}/{n} '
                       f'subscribers)' for name, n in need.items()
                       if self._outputs[name].get_subscription_count() < n]
            if self.count_publishers(ROTOR_COMMAND) < 1:
                missing.append(f'{ROTOR_COMMAND} (no publisher)')
            missing += self.wiring.missing()
            missing += [f'{name} (not wired yet)' for name in self.wiring.graph_nodes
                        if name not in self._wired]
            if not missing:
                break
            if time.monotonic() > deadline:
                raise TimeoutError(f'after {self.graph_timeout:g} s still waiting for '
                                   f'{", ".join(missing)}')
            self._wait(0.05)                   # discovery has no event in rclpy: poll
        if self._reports is not None:
            self.destroy_subscription(self._reports)
            self._reports = None

    def _node_report(self, msg):
        """Note the graph nodes whose /diagnostics say ``wired: yes``."""
        for status in msg.status:
            if status.name in self.wiring.graph_nodes and any(
                    kv.key == 'wired' and kv.value == 'yes' for kv in status.values):
                self._wired.add(status.name)

    def _wait_limit(self, t):
        """Return the wall time [s] the lockstep may wait at ``t`` before it is a stall.

        ``stall_timeout`` once the controller and the detector have answered; before their
        first answer the nodes are still starting (imports, gain schedules, loading or on a
        cold cache compiling their kernels), which ``graph_timeout`` bounds.
        """
        starting = self._command is None or (self._detector_t is None
                                             and self._detector_behind(t))
        return max(self.stall_timeout, self.graph_timeout) if starting else self.stall_timeout

    def _await_command(self, t):
        """Lockstep: handle messages until a command stamped >= t [s] is in (re-sending)."""
        began = time.monotonic()
        last_send = began
        while self._command is None or self._command.t < t - _EPS_T or \
                self._detector_behind(t):
            if not self.context.ok():
                raise ExternalShutdownException()
            now = time.monotonic()
            limit = self._wait_limit(t)
            if now - began > limit:
                what = (f'fault detector heartbeat (newest: {self._detector_t} s)'
                        if self._detector_behind(t) else 'rotor command')
                raise TimeoutError(f'no {what} for t = {t:.3f} s within {limit:g} s')
            if now - last_send >= self.resend_after:
                last_send = now
                self.stats['resends'] += 1
                self._publish_clock(self.component.t)
                self._publish(self.component.resend(sensors=self._detector_behind(t)))
            self._wait(last_send + self.resend_after - now)
        return self._command, self._command_wall

    def run(self, executor):
        """Step the vehicle until the duration, or ``linger`` after touchdown.

        Everything runs on the calling thread: ``executor`` (holding this node) handles the
        commands and the detector's heartbeat while the loop waits for them, so no message
        crosses threads (a hand-over between two Python threads costs a wake and the GIL).
        """
        self._executor = executor
        comp = self.component
        self.wait_for_graph()
        t0 = comp.t
        self._publish_clock(t0)
        sent_wall = time.perf_counter()
        self._publish(comp.start(t0))
        wall0 = time.perf_counter()
        k = 0
        end = math.inf
        while comp.t < end - _EPS_T:
            if not self.context.ok():
                raise ExternalShutdownException()
            t_k = t0 + k * self.period
            if self.mode == 'lockstep':
                cmd, arrived = self._await_command(t_k)
                self.stats['round_trip_ms'].append((arrived - sent_wall) * 1e3)
            else:
                due = wall0 + (t_k - t0)
                while time.perf_counter() < due:
                    self._wait(due - time.perf_counter())
                cmd = self._command
                age = math.inf if cmd is None else t_k - cmd.t
                self.stats['command_age_ms'].append(age * 1e3)
                if age > self.period + _EPS_T:
                    self.stats['deadline_misses'] += 1
            if cmd is not None:
                comp.handle(ROTOR_COMMAND, cmd, t_k)
            began = time.perf_counter()
            out, clock_due = [], False
            for _ in range(self.steps):
                step_out = comp.step()
                if any(name == TOUCHDOWN for name, _ in step_out):
                    end = min(end, comp.t + self.linger)
                clock_due |= self._clock_tick.due(comp.t)
                out += step_out
            # One burst per period (a subscriber takes it in one wake), the controller's
            # odometry first: it is what the next period waits for.
            out.sort(key=lambda item: item[0] != ODOM)
            self._publish(out[:1])
            sent_wall = time.perf_counter()
            if clock_due:
                self._publish_clock(comp.t)
            self._publish(out[1:])
            self.stats['step_wall_ms'].append((time.perf_counter() - began) * 1e3)
            self.stats['periods'] += 1
            k += 1
            if self.duration and comp.t >= self.duration - _EPS_T:
                break
        self.stats['sim_time'] = comp.t - t0
        self.stats['wall_time'] = time.perf_counter() - wall0
        self.get_logger().info(f'stopped stepping at t = {comp.t:.3f} s '
                               f'({self.stats["sim_time"] / self.stats["wall_time"]:.2f}x '
                               f'real time)')

    def write_stats(self):
        """Write the timing statistics to ``stats_file`` (percentiles, not every sample)."""
        if not self.stats_file:
            return
        out = {k: v for k, v in self.stats.items() if not isinstance(v, list)}
        for key in ('round_trip_ms', 'command_age_ms', 'step_wall_ms'):
            values = np.asarray([v for v in self.stats[key] if math.isfinite(v)])
            if values.size:
                out[key] = {f'p{q}': float(np.percentile(values, q)) for q in (50, 90, 99, 100)}
        with open(self.stats_file, 'w', encoding='utf-8') as f:
            json.dump(out, f, indent=2)


def main(args=None):
    """Run the simulator node: construct, wait for the graph, step; exit 1 on a stall."""
    init_node_process(args)
    node = executor = None
    code = 0
    try:
        try:
            node = SimulatorNode()
        except CONFIG_ERRORS as exc:
            exit_on_config_error(SIMULATOR, exc)
        executor = DrainingExecutor()
        executor.add_node(node)
        try:
            node.run(executor)
        except TimeoutError as exc:
            print(f'{SIMULATOR}: error: {exc}', file=sys.stderr, flush=True)
            code = 1
        except Exception:               # noqa: BLE001 - a publish racing the SIGINT shutdown
            if node.context.ok():
                raise
            raise ExternalShutdownException() from None
        node.write_stats()
        if code == 0:
            spin_until_shutdown(executor)       # idle until shut down (SIGINT)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.write_stats()
        finish_node_process(node)
    if code:
        raise SystemExit(code)


if __name__ == '__main__':
    main()
