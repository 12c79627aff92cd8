"""The generic ROS 2 node around one core component, and the ``main`` of every node module.

A component (core.graph.Component protocol) names its contract topics and reacts to samples::

    name, inputs, outputs, slow_inputs, period
    start(t) / handle(topic, sample, t) / tick(t) -> [(topic, sample), ...]
    validate(topic, sample)   # optional: raise InvalidSample to drop a sample

:class:`ComponentNode` subscribes each input with the contract QoS, converts each message
(:func:`.convert.decode`; the high-rate topics arrive as CDR bytes, ``raw=True``, and are
published as bytes, :func:`.convert.encode`), checks its stamp (:class:`.convert.StampCheck`)
and lets the component check it (``validate``: the map's geometry), calls ``handle`` and
publishes what it returns; ``t`` is always the node clock's now() [s] (simulated time with
``use_sim_time``). A bad message (any :class:`~quad_emergency.core.signals.InvalidSample`) is
logged (one line per topic per second, naming the topic, the field and the value), counted and
dropped; the component never sees it (:class:`InputGuard`, which the simulator node uses too).

Inputs in ``slow_inputs`` are handled on one worker thread, one at a time, the newest sample
of a topic replacing an older one still waiting, so the executor keeps serving the fast
inputs and the timers meanwhile.

Inputs in the component's ``latched_first`` (the detector's /emergency/trim) come first: the
other inputs are held, in arrival order, until each of them has arrived or is known to have no
sample (:class:`LatchedFirst`), so a restarted node acts on what is in force before it acts on
anything else.

Executor: a single-threaded :class:`~.executor.DrainingExecutor` (about half the CPU per
message of rclpy's SingleThreadedExecutor: one cached wait set, every queued message of a
ready subscription handled per wake) plus that one worker. Every fast callback (inputs, tick,
diagnostics) runs on the executor thread, in order, so a component sees its fast inputs
serialised as on the in-process bus. The MultiThreadedExecutor would instead run callbacks
of a reentrant group concurrently (a component would need locks everywhere) and, with a
mutually exclusive group, block fast inputs behind a slow one; it also costs more per
callback in rclpy. Only the slow handler runs concurrently with the fast ones: it must treat
state the fast handlers rebind as read-only snapshots.

``/diagnostics`` (diagnostic_msgs/DiagnosticArray, every ``diagnostics_period``, 1 s of the
node clock by default) reports per topic the messages received, published and rejected (with
the last reason); level WARN after a rejection or a superseded slow sample since the previous
report, ERROR after a failing handler (docs/ros.md "Bad messages and diagnostics").
"""

from collections import deque
import faulthandler
import signal
import threading
import time
import traceback

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.exceptions import ParameterException
from rclpy.node import Node

from ..core import signals
from ..core.fileio import ConfigError
from ..core.topics import DIAGNOSTICS, NODES, peers
from . import convert
from .executor import DrainingExecutor
from .params import (ParameterError, declare_checked, exit_on_config_error,
                     reject_unknown_parameters)
from .qos import profile

DIAGNOSTICS_PERIOD = 1.0   # s, node clock, default of the parameter diagnostics_period
LOG_THROTTLE = 1.0         # s of wall time between two log lines about the same topic
#: Errors of a node's construction that are configuration errors (exit code 2).
CONFIG_ERRORS = (ConfigError, ParameterException)
#: [s] wall: a node whose clean-up (node, rclpy, DDS participant) takes longer prints every
#: thread's stack and exits with code 1 instead of hanging until the launcher's SIGKILL. Below
#: the launcher's SIGINT stage (``ProcessGroup.stop``, 10 s). It was 4 s until one
#: emergency_guidance took longer in rclpy's ``destroy_node`` on a slow host (2026-12-22).
SHUTDOWN_WATCHDOG = 8.0
#: The /diagnostics codes and messages of the three levels.
_HEALTH = {signals.OK: ('ok', 'ok'),
           signals.WARN: ('rejected_input', 'rejected or superseded input'),
           signals.ERROR: ('handler_failed', 'a handler failed')}


class _Counters:
    """Per-topic message counts and the latest problems, shared by the two threads."""

    def __init__(self):
        self.lock = threading.Lock()
        self.received, self.published, self.rejected = {}, {}, {}
        self.superseded, self.failed, self.last_reason = {}, {}, {}
        self.held, self.skipped = {}, {}
        self.warn = self.error = False

    def add(self, table, topic, reason=None, warn=False, error=False):
        with self.lock:
            table[topic] = table.get(topic, 0) + 1
            if reason is not None:
                self.last_reason[topic] = reason
            self.warn |= warn
            self.error |= error

    def report(self):
        """Return (level, values) and reset the level for the next period."""
        with self.lock:
            level = signals.ERROR if self.error else signals.WARN if self.warn else signals.OK
            self.warn = self.error = False
            values = {}
            for label, table in (('received', self.received), ('published', self.published),
                                 ('held', self.held), ('skipped', self.skipped),
                                 ('rejected', self.rejected),
                                 ('superseded', self.superseded), ('failed', self.failed)):
                for topic, count in sorted(table.items()):
                    values[f'{label} {topic}'] = str(count)
            for topic, reason in sorted(self.last_reason.items()):
                values[f'last problem {topic}'] = reason
            return level, values


def declare_frames(node):
    """Declare ``map_frame`` and ``base_frame``; return the :class:`.convert.Frames`."""
    return convert.Frames(
        map=declare_checked(node, 'map_frame', 'map', description='world ENU frame'),
        base=declare_checked(node, 'base_frame', 'base_link',
                             description='body FLU frame of the vehicle'))


class InputGuard:
    """Check every message a node receives; count, log and report what it rejects.

    Declares the parameters ``max_stamp_age`` and ``max_stamp_lead`` [s] (see
    :class:`.convert.StampCheck`) and ``diagnostics_period`` [s] (default
    :data:`DIAGNOSTICS_PERIOD`), and publishes the node's ``/diagnostics`` that often (node
    clock).

    Parameters
    ----------
    node : rclpy.node.Node
    frames : convert.Frames
    validate : callable, optional
        ``validate(topic, sample)`` raising InvalidSample (a component's own checks).
    """

    def __init__(self, node, frames, validate=None):
        self.node = node
        self.frames = frames
        self.validate = validate
        self.stamps = convert.StampCheck(
            declare_checked(node, 'max_stamp_age', convert.StampCheck.max_age, 's',
                            'reject a sensor or command message stamped this much before the '
                            'newest one on its topic', (0.0, 3600.0)),
            declare_checked(node, 'max_stamp_lead', convert.StampCheck.max_lead, 's',
                            'reject a message stamped this much after the node clock',
                            (0.0, 3600.0)))
        self.period = declare_checked(node, 'diagnostics_period', DIAGNOSTICS_PERIOD, 's',
                                      'between two /diagnostics reports (node clock)',
                                      (0.01, 3600.0))
        self.counters = _Counters()
        self.state = {}                  # further values of every report (e.g. 'wired')
        self._last_log = {}
        self._publisher = None

    def start(self):
        """Create the /diagnostics publisher and its timer (after the parameters are checked)."""
        self._publisher = self.node.create_publisher(convert.converter(DIAGNOSTICS).msg_type,
                                                     DIAGNOSTICS, profile(DIAGNOSTICS))
        self.node.create_timer(self.period, self.report)

    def accept(self, name, msg, t, clock_runs=None):
        """Return the sample of ``msg`` received on ``name`` at ``t`` [s], or None if rejected.

        ``msg`` is a message object, or CDR bytes on a raw topic (:func:`.convert.takes_raw`).

        ``t`` is the receiver's clock; the future check waits until it runs (``clock_runs``,
        default ``t > 0``: with ``use_sim_time`` the clock reads 0 until /clock arrives).
        """
        try:
            sample = convert.decode(name, msg, self.frames, t)
            stamp = sample.t if isinstance(msg, bytes) else self.stamps.stamp(msg)
            self.stamps.check(name, stamp, t if (t > 0.0 if clock_runs is None else clock_runs)
                              else None)
            if self.validate is not None:
                self.validate(name, sample)
        except signals.InvalidSample as exc:
            self.counters.add(self.counters.rejected, name, reason=str(exc), warn=True)
            self.log(name, f'rejected a message: {exc}')
            return None
        self.stamps.accepted(name, stamp)
        self.counters.add(self.counters.received, name)
        return sample

    def log(self, key, text, error=False):
        """Log ``text`` at most once per :data:`LOG_THROTTLE` [s] of wall time per ``key``."""
        now = time.monotonic()           # logging only: wall time, not the control clock
        if now - self._last_log.get(key, -float('inf')) < LOG_THROTTLE:
            return
        self._last_log[key] = now
        logger = self.node.get_logger()
        (logger.error if error else logger.warning)(f'{key}: {text}')

    def report(self):
        """Publish the node's /diagnostics (the level since the last report, the counters)."""
        level, values = self.counters.report()
        values.update(self.state)
        code, message = _HEALTH[level]
        t = self.node.get_clock().now().nanoseconds * 1e-9
        self._publisher.publish(convert.to_msg(DIAGNOSTICS, signals.ComponentStatus(
            t, self.node.get_name(), level, code, message, None, values)))


class _SlowWorker(threading.Thread):
    """Handle slow inputs one at a time; a newer sample of a topic replaces a waiting one."""

    def __init__(self, node):
        super().__init__(daemon=True, name=f'{node.get_name()}-slow')
        self.node = node
        self.pending = {}            # topic -> (sample, t); dicts keep arrival order
        self.wake = threading.Condition()
        self.stopping = False

    def submit(self, topic, sample, t):
        with self.wake:
            if topic in self.pending:
                self.node.counters.add(self.node.counters.superseded, topic, warn=True)
            self.pending.pop(topic, None)
            self.pending[topic] = (sample, t)
            self.wake.notify()

    def stop(self, timeout=1.0):
        with self.wake:
            self.stopping = True
            self.wake.notify()
        if self.is_alive():
            self.join(timeout)

    def run(self):
        while True:
            with self.wake:
                while not self.pending and not self.stopping:
                    self.wake.wait()
                if self.stopping:
                    return
                topic = next(iter(self.pending))
                sample, t = self.pending.pop(topic)
            self.node.call(topic, self.node.component.handle, topic, sample, t)


class LatchedFirst:
    """Hold a node's inputs until its component's ``latched_first`` inputs are settled.

    A latched input is settled when its sample has arrived, or when it is known to have none:
    a transient-local sample is sent by its writer once the writer has matched the
    subscription (which can lag the subscription's own match by over a second), so a
    publisher matched for ``latched_grace`` [s] without a sample has none; with no
    publisher at all after ``latched_wait`` [s] the node starts without it (a warning). Both
    are wall times (a steady-clock timer): in lockstep, simulated time stands still while the
    detector is silent. The other inputs received meanwhile are kept in arrival order (at
    most :attr:`MAX_HELD`; beyond, the oldest is dropped and counted as rejected) and handed
    to the component, after the latched sample, once everything is settled. Counted per topic
    as ``held`` in /diagnostics.

    Parameters
    ----------
    node : ComponentNode
        Declares ``latched_grace`` (3 s) and ``latched_wait`` (5 s) on it.
    topics : sequence of str
        The component's ``latched_first``.
    """

    MAX_HELD = 10000              # about 4 s of the detector's 2.5 kHz of inputs
    POLL = 0.02                   # [s] wall, between two looks at the matched publishers

    def __init__(self, node, topics):
        self.node = node
        self.waiting = list(topics)
        self.grace = declare_checked(node, 'latched_grace', 3.0, 's',
                                     'after its publisher matched, a latched input in '
                                     'latched_first without a sample is taken to have none',
                                     (0.0, 60.0))
        self.wait = declare_checked(node, 'latched_wait', 5.0, 's',
                                    'with no publisher of a latched_first input this long after '
                                    'start, the node starts without it', (0.0, 3600.0))
        self.held = deque()
        self._subscriptions = {}
        self._matched = {}            # topic -> wall time its publisher was first seen
        self._began = None
        self._timer = None

    def start(self, subscriptions):
        """Begin waiting: ``subscriptions`` maps each input topic to its rclpy Subscription."""
        self._subscriptions = subscriptions
        self._began = time.monotonic()
        self._timer = self.node.create_timer(self.POLL, self._poll,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def settled(self):
        """True once no latched input is awaited (the node then stops asking)."""
        return not self.waiting

    def hold(self, name, sample, t):
        """Keep a sample of another input until the latched ones are settled."""
        if len(self.held) >= self.MAX_HELD:
            old, _, _ = self.held.popleft()
            self.node.counters.add(self.node.counters.rejected, old, warn=True,
                                   reason=f'dropped: more than {self.MAX_HELD} samples held '
                                          f'while waiting for {", ".join(self.waiting)}')
        self.held.append((name, sample, t))
        self.node.counters.add(self.node.counters.held, name)

    def arrived(self, name):
        """The latched sample of ``name`` has been handled: settle it."""
        self._settle(name, f'{name} arrived')

    def _poll(self):
        now = time.monotonic()
        for name in list(self.waiting):
            if self._subscriptions[name].get_publisher_count() > 0:
                first = self._matched.setdefault(name, now)
                if now - first >= self.grace:
                    self._settle(name, f'{name}: no latched sample {self.grace:g} s after its '
                                       f'publisher matched (none in force)')
            elif name not in self._matched and now - self._began >= self.wait:
                self.node.get_logger().warning(
                    f'{name}: no publisher {self.wait:g} s after start; starting without it')
                self._settle(name, f'{name}: no publisher')

    def _settle(self, name, why):
        if name not in self.waiting:
            return
        self.waiting.remove(name)
        if self.waiting:
            return
        if self._timer is not None:
            self._timer.cancel()
            self.node.destroy_timer(self._timer)
        held, self.held = self.held, deque()
        self.node.get_logger().info(f'inputs released ({why}); {len(held)} held sample(s) '
                                    f'handed over')
        for topic, sample, t in held:
            self.node.dispatch(topic, sample, t)


def parse_graph_nodes(text, own):
    """Return the contract node names of a comma-separated ``graph_nodes`` value.

    Raises
    ------
    ParameterError
        For a name that is not a contract node, or is the node's own role ``own``.
    """
    nodes = tuple(n.strip() for n in str(text).split(',') if n.strip())
    unknown = [f'{n} (this node itself)' if n == own else n for n in nodes
               if n not in NODES or n == own]
    if unknown:
        raise ParameterError(f"parameter 'graph_nodes': unknown node(s) {', '.join(unknown)}; "
                             f"expected some of {', '.join(n for n in NODES if n != own)}")
    return nodes


class Wiring:
    """Whether a node's DDS endpoints are matched with the contract's among the graph's nodes.

    Discovery runs between every pair of participants on its own, and a reliable writer
    sends only to readers it has matched (a transient-local one sends its latched sample on
    the match), so a node seen in the graph may still not hear, or not be heard by, another
    for a second or more. Measured in launches before this existed: the failure
    declaration reached the guidance or the controller 0.5-1.5 s late in about one launch
    of two when the failure came 1 s into the flight, whatever the heartbeat period.

    Declares ``graph_nodes`` (the other contract nodes that run with this one, comma
    separated; empty: none to wait for). While not all matched it polls every
    :attr:`POLL` of wall time; once they are, ``InputGuard.state['wired']`` is 'yes' and a
    /diagnostics report goes out at once, then every :attr:`REPORT` while the node clock
    still reads 0 (a lockstep simulator holding t = 0 until every node is wired hears one
    whenever its own reader matches).

    Parameters
    ----------
    node : rclpy.node.Node
        With an ``InputGuard`` as ``node.guard``.
    role : str
        The node's contract name (its own endpoints do not count).
    """

    POLL = 0.05            # [s] wall between two looks at the matched counts
    REPORT = 0.25          # [s] wall between two reports of 'wired' while the clock reads 0

    def __init__(self, node, role):
        self.node = node
        self.graph_nodes = parse_graph_nodes(declare_checked(
            node, 'graph_nodes', '', description=(
                "the other contract nodes that run with this one, e.g. 'simulator,"
                "trim_controller' (the launcher names all): it reports on /diagnostics "
                "(wired: yes) once each contract topic between them is matched both ways")),
            role)
        self.inputs, self.outputs = peers(role, self.graph_nodes)
        self.subscriptions, self.publishers = {}, {}
        self.wired = False
        self._timer = None
        self._last_report = -float('inf')

    def watch(self, subscriptions, publishers):
        """Look at ``{topic: Subscription}`` and ``{topic: Publisher}`` (those in the contract
        between the graph's nodes, :attr:`inputs` and :attr:`outputs`) in :meth:`missing`."""
        self.subscriptions = {k: v for k, v in subscriptions.items() if k in self.inputs}
        self.publishers = {k: v for k, v in publishers.items() if k in self.outputs}

    def start(self, subscriptions, publishers):
        """:meth:`watch` them and report on /diagnostics once all are matched."""
        self.watch(subscriptions, publishers)
        self.node.guard.state['wired'] = 'no'
        self._timer = self.node.create_timer(self.POLL, self._poll,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))

    def missing(self):
        """Return what is not matched yet, e.g. ['/emergency/fault: 1/2 subscribers']."""
        seen = [(name, sub.get_publisher_count(), self.inputs[name], 'publishers')
                for name, sub in self.subscriptions.items()]
        seen += [(name, pub.get_subscription_count(), self.outputs[name], 'subscribers')
                 for name, pub in self.publishers.items()]
        return [f'{name}: {n}/{want} {what}' for name, n, want, what in seen if n < want]

    def _poll(self):
        now = time.monotonic()
        if not self.wired:
            if self.missing():
                return
            self.wired = True
            self.node.guard.state['wired'] = 'yes'
            if self.graph_nodes:
                self.node.get_logger().info(
                    f'matched with {", ".join(self.graph_nodes)} on every contract topic')
        if self.node.get_clock().now().nanoseconds != 0:
            self._timer.cancel()              # the flight runs: the periodic reports follow
            self.node.destroy_timer(self._timer)
            return
        if now - self._last_report >= self.REPORT:
            self._last_report = now
            self.node.guard.report()


class ComponentNode(Node):
    """A rclpy node that runs one core component (see the module docstring).

    Parameters
    ----------
    component_factory : callable
        ``component_factory(node)`` returns the component; it reads and declares its
        parameters on ``node`` (see :mod:`.params`) and raises ConfigError on bad ones.
    node_name : str
        Default node name (``-r __node:=...`` renames it).
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``context``).

    Parameters of the node itself: ``map_frame`` ('map'), ``base_frame`` ('base_link'),
    ``max_stamp_age`` and ``max_stamp_lead`` (:class:`InputGuard`), and for a component with
    ``latched_first`` inputs ``latched_grace`` and ``latched_wait`` (:class:`LatchedFirst`).
    After the factory, an override naming an undeclared parameter is a ParameterError.
    """

    def __init__(self, component_factory, node_name, **kwargs):
        super().__init__(node_name, **kwargs)
        self._clock_handle = self.get_clock().handle
        try:
            self.frames = declare_frames(self)
            self.component = component_factory(self)
            self.guard = InputGuard(self, self.frames, getattr(self.component, 'validate', None))
            latched = tuple(getattr(self.component, 'latched_first', ()))
            self._latched = LatchedFirst(self, latched) if latched else None
            self._filtered = frozenset(getattr(self.component, 'filtered_inputs', ()))
            self._wiring = Wiring(self, self.component.name)
            reject_unknown_parameters(self)
            self._check_component()
        except BaseException:
            self.destroy_node()
            raise
        self.guard.start()
        self.counters = self.guard.counters
        self._outputs = {
            name: self.create_publisher(convert.converter(name).msg_type, name, profile(name))
            for name in self.component.outputs}
        self._worker = _SlowWorker(self)
        if self.component.slow_inputs:
            self._worker.start()
        self.call('start', self.component.start, self.now())
        subscriptions = {
            name: self.create_subscription(convert.converter(name).msg_type, name,
                                           lambda msg, name=name: self._receive(name, msg),
                                           profile(name), raw=convert.takes_raw(name))
            for name in self.component.inputs}
        if self._latched is not None:
            self._latched.start(subscriptions)
        self._wiring.start(subscriptions, self._outputs)
        if self.component.period:
            self.create_timer(float(self.component.period),
                              lambda: self.call('tick', self.component.tick, self.now()))

    def _check_component(self):
        c = self.component
        for name in tuple(c.inputs) + tuple(c.outputs):
            convert.converter(name)                          # KeyError naming an unknown one
        for what in ('slow_inputs', 'latched_first', 'filtered_inputs'):
            stray = set(getattr(c, what, ())) - set(c.inputs)
            if stray:
                raise ConfigError(f'{c.name}: {what} {sorted(stray)} are not inputs')
        if c.period is not None and not float(c.period) > 0.0:
            raise ConfigError(f'{c.name}: period must be > 0 s or None, got {c.period!r}')

    def now(self):
        """Return the node clock's time [s] (simulated time with use_sim_time)."""
        return self._clock_handle.get_now().nanoseconds * 1e-9   # Clock.now() without a Time

    def _receive(self, name, msg):
        if name in self._filtered and self._passes_over(name, msg):
            return
        t = self.now()
        sample = self.guard.accept(name, msg, t)
        if sample is None:
            return
        latched = self._latched
        if latched is not None and not latched.settled:
            if name not in latched.waiting:
                latched.hold(name, sample, t)
                return
            self.dispatch(name, sample, t)
            latched.arrived(name)
            return
        self.dispatch(name, sample, t)

    def _passes_over(self, name, msg):
        """Return True (counted as skipped) for a message the component does not want.

        Decided on the header stamp alone (:meth:`Component.wants`), before the message is
        read or checked: nothing acts on it. Not while latched inputs are being settled, and
        not for a message whose stamp cannot be read or is stale (the guard then says what
        is wrong: a stale stream is a fault to report, not a sample to pass over).
        """
        if self._latched is not None and not self._latched.settled:
            return False
        stamp = convert.header_stamp(msg)
        if stamp is None or self.guard.stamps.stale(name, stamp) or \
                self.component.wants(name, stamp):
            return False
        self.counters.add(self.counters.skipped, name)
        return True

    def dispatch(self, name, sample, t):
        """Hand an accepted sample to the component (a slow input to the worker)."""
        if name in self.component.slow_inputs:
            self._worker.submit(name, sample, t)
        else:
            self.call(name, self.component.handle, name, sample, t)

    def call(self, what, method, *args):
        """Call a component method and publish its outputs; log and count an exception."""
        try:
            outputs = method(*args)
            for name, sample in outputs or ():
                self.publish(name, sample)
        except Exception as exc:   # a component bug must not take the node down; it is reported
            if not self.context.ok():
                return             # a publish racing the shutdown (SIGINT): nothing to report
            self.counters.add(self.counters.failed, what, reason=f'{type(exc).__name__}: {exc}',
                              error=True)
            self.guard.log(what, f'{what} failed:\n{traceback.format_exc()}', error=True)

    def publish(self, name, sample):
        """Convert ``sample`` and publish it on output topic ``name``."""
        publisher = self._outputs.get(name)
        if publisher is None:
            raise KeyError(f'{self.component.name} published on {name}, which is not one of '
                           f'its outputs {tuple(self.component.outputs)}')
        publisher.publish(convert.encode(name, sample, self.frames, self.now()))
        self.counters.add(self.counters.published, name)

    def destroy_node(self):
        """Stop the slow worker, then destroy the node."""
        worker = getattr(self, '_worker', None)
        if worker is not None:
            worker.stop()
        return super().destroy_node()


def ignore_python_sigint():
    """Leave SIGINT to rclpy: call before ``rclpy.init``.

    rclpy's handler shuts the context down (the executor then ends with
    ExternalShutdownException) and chains to the handler it found; a Python-level handler
    raising there (KeyboardInterrupt, SystemExit) can land inside a C++ call such as
    ``take_message`` and surface as a RuntimeError with exit code 1 instead of a clean stop.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def init_node_process(args=None):
    """Start rclpy in a node process: call first in every node's ``main``.

    SIGINT is left to rclpy (:func:`ignore_python_sigint`), and a SIGTERM (the launcher's
    second stop signal, after SIGINT did not stop the node within its timeout) first prints
    the stack of every Python thread, so a node that does not stop says where it is.
    """
    ignore_python_sigint()
    rclpy.init(args=args)
    faulthandler.register(signal.SIGTERM, all_threads=True, chain=True)


def finish_node_process(node):
    """Destroy ``node`` (None: none built), shut rclpy down and free its DDS participant.

    All of it within :data:`SHUTDOWN_WATCHDOG` [s] of wall time, else the stacks of every
    thread go to stderr and the process exits with code 1 (faulthandler's watchdog): a hang in
    clean-up is reported where it happened, not by a SIGKILL. The context is destroyed here,
    not at interpreter exit, so the watchdog covers the DDS participant's destruction too.
    """
    faulthandler.dump_traceback_later(SHUTDOWN_WATCHDOG, exit=True)
    try:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        rclpy.get_default_context().destroy()
    finally:
        faulthandler.cancel_dump_traceback_later()


def spin_until_shutdown(executor, context=None):
    """Spin ``executor`` until its context shuts down; return quietly when it does.

    A shutdown (rclpy's SIGINT handler, ``try_shutdown``) can land between the executor's
    ``context.ok()`` check and its wait-set construction, which then raises ``RCLError``
    ("the given context is not valid") rather than ``ExternalShutdownException``. Any
    exception raised once the context is no longer ok is that race and ends the spin; one
    raised while the context is still ok is a real failure and propagates.
    """
    context = context if context is not None else executor.context
    try:
        executor.spin()
    except ExternalShutdownException:
        pass
    except Exception:                  # noqa: BLE001 - re-raised unless it is the shutdown race
        if context.ok():
            raise


def run_component_node(component_factory, node_name, args=None):
    """Run a :class:`ComponentNode` until shutdown: the ``main(args=None)`` of a node module.

    ``rclpy.init(args)`` -> construct -> spin a :class:`~.executor.DrainingExecutor`; Ctrl-C
    or an external shutdown ends it quietly; the node is destroyed and rclpy shut down. A
    configuration error during construction prints one line and exits with code 2.
    """
    init_node_process(args)
    node = None
    try:
        try:
            node = ComponentNode(component_factory, node_name)
        except CONFIG_ERRORS as exc:
            exit_on_config_error(node_name, exc)
        executor = DrainingExecutor()
        executor.add_node(node)
        spin_until_shutdown(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        finish_node_process(node)
