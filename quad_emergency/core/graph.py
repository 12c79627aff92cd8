"""Components wired by topic name, and the in-process bus that runs them without ROS.

Every part of the emergency system (simulator, detector, controller, landing-spot selector,
planner, guidance) is a :class:`Component`: it names the topics of :mod:`.topics` it subscribes
to and publishes, and reacts to samples (:mod:`.signals`) with the samples it publishes. The
same objects run

* in one process on an :class:`InProcessBus` (``quad-emergency mission``, ``simulate``, the
  tests and campaigns): deterministic, driven by the simulator's steps, and
* as ROS 2 nodes (``quad_emergency.ros``): one component per node, each topic a DDS topic,

so the wiring (which component hears what) is the topic contract itself and cannot drift
between the two.

Time. The simulator component owns time: the bus steps it and delivers what it publishes, in
publication order, to the subscribers in the order they were added (a component's outputs are
delivered before the next simulator step). A component whose handling of an input is *slow*
(:attr:`Component.slow_inputs`: spot selection, planning) runs off the control path on a real
vehicle, so the bus delays the outputs of such a call by its measured wall time (or a fixed
``slow_latency``), rounded up to whole simulator steps: planning latency costs simulated time
here as it does over DDS.
"""

import math
import time
from collections import deque

from .topics import topic


class Component:
    """Base of the graph's components (override what a component needs).

    Attributes
    ----------
    name : str
        Node name (one of :data:`.topics.NODES`, or a tool's own name).
    inputs, outputs : tuple of str
        Contract topics subscribed to and published.
    slow_inputs : tuple of str
        Inputs whose handling may take long (run off the executor by a node; delayed by
        their compute time on the in-process bus).
    period : float or None
        [s] if set, :meth:`tick` is called every ``period`` of (simulated) time.
    latched_first : tuple of str
        Latched inputs whose sample, if one has been published, must reach the component
        before any of its other inputs (a restarted detector must hear of a declaration before
        it looks at a sensor sample). The in-process bus delivers in publication order, which
        already guarantees it; a ROS node holds the other inputs until each of these has
        arrived or is known to have none (:class:`~quad_emergency.ros.node.LatchedFirst`).
    filtered_inputs : tuple of str
        Stamped inputs whose samples :meth:`wants` may pass over, unread, by their stamp
        alone (the guidance needs one 500 Hz odometry sample in five): the bus does not
        deliver them, and a node drops them before it reads the message.
    """

    name = 'component'
    inputs = ()
    outputs = ()
    slow_inputs = ()
    period = None
    latched_first = ()
    filtered_inputs = ()

    def start(self, t):
        """Return the samples to publish once at start-up, ``[(topic, sample)]``."""
        return []

    def validate(self, topic_name, sample):
        """Raise :class:`~.signals.InvalidSample` if ``sample`` must not be acted on.

        The checks only a component can make (against its map, say); a ROS node calls it on
        every received sample before :meth:`handle` (the message conversion checks the rest).
        """

    def handle(self, topic_name, sample, t):
        """React to ``sample`` received on ``topic_name`` at time ``t`` [s]; return outputs."""
        return []

    def wants(self, topic_name, stamp):
        """Return False if a sample of ``topic_name`` stamped ``stamp`` [s] changes nothing.

        Asked for :attr:`filtered_inputs` only, before the sample is read; what it answers
        may depend on the component's state, not on the rest of the sample.
        """
        return True

    def tick(self, t):
        """Return the samples to publish at the periodic tick at time ``t`` [s]."""
        return []


class BusError(RuntimeError):
    """A component published on a topic it does not declare, or the wiring is invalid."""


class InProcessBus:
    """Run components in one process, driven by a simulator component (see module docstring).

    Parameters
    ----------
    components : sequence of Component
        The first with a ``step()`` method is the clock (the simulator); delivery to the
        subscribers of a topic follows this order.
    slow_latency : float or 'measured'
        Delay of a slow handler's outputs [s]: its measured wall time (default) or a fixed
        value (0 for none), rounded up to whole steps.

    Raises
    ------
    BusError
        If no component can step time, or a declared topic is not in the contract.
    """

    def __init__(self, components, slow_latency='measured'):
        self.components = list(components)
        clocks = [c for c in self.components if hasattr(c, 'step')]
        if not clocks:
            raise BusError('no component steps time (a simulator component is needed)')
        self.clock = clocks[0]
        self.slow_latency = slow_latency
        self.subscribers = {}                     # topic -> [(component, filtered)]
        for c in self.components:
            for name in tuple(c.inputs) + tuple(c.outputs):
                topic(name)                       # KeyError names an unknown topic
            stray = set(c.filtered_inputs) - set(c.inputs)
            if stray:
                raise BusError(f'{c.name}: filtered_inputs {sorted(stray)} are not inputs')
            for name in c.inputs:
                self.subscribers.setdefault(name, []).append((c, name in c.filtered_inputs))
        self._queue = deque()
        self._delayed = []                        # (due time, seq, topic, sample)
        self._seq = 0
        self._ticks = {id(c): None for c in self.components if c.period}
        self.counts = {}                          # topic -> samples published
        self.slow_wall = {}                       # component name -> [wall s of each call]
        self.t = None

    # -- publication ------------------------------------------------------------------------
    def _publish(self, source, outputs):
        for name, sample in outputs:
            if name not in source.outputs:
                raise BusError(f'{source.name} published on {name}, which it does not '
                               f'declare (outputs: {", ".join(source.outputs) or "none"})')
            self.counts[name] = self.counts.get(name, 0) + 1
            self._queue.append((name, sample))

    def _deliver(self, t):
        """Deliver queued samples (and what they cause) until nothing is left."""
        while self._queue:
            name, sample = self._queue.popleft()
            for c, filtered in self.subscribers.get(name, ()):
                if filtered and not c.wants(name, sample.t):
                    continue
                if name in c.slow_inputs:
                    began = time.perf_counter()
                    out = c.handle(name, sample, t)
                    wall = time.perf_counter() - began
                    self.slow_wall.setdefault(c.name, []).append(wall)
                    if out:
                        self._delay(c, out, t, wall)
                else:
                    self._publish(c, c.handle(name, sample, t))

    def _delay(self, source, outputs, t, wall):
        delay = wall if self.slow_latency == 'measured' else float(self.slow_latency)
        dt = self.clock.dt
        due = t + math.ceil(delay / dt - 1e-9) * dt
        for name, sample in outputs:
            if name not in source.outputs:
                raise BusError(f'{source.name} published on {name}, which it does not '
                               f'declare')
            self._seq += 1
            self._delayed.append((due, self._seq, name, sample))
        self._delayed.sort()

    # -- running ----------------------------------------------------------------------------
    def start(self):
        """Start every component (their start-up outputs are delivered at the clock's time)."""
        self.t = self.clock.t
        for c in self.components:
            self._publish(c, c.start(self.t))
        self._deliver(self.t)

    def spin_once(self):
        """Step the clock once, deliver its outputs, due delayed samples and ticks."""
        out = self.clock.step()
        t = self.t = self.clock.t
        self._publish(self.clock, out)
        while self._delayed and self._delayed[0][0] <= t + 1e-9:
            _, _, name, sample = self._delayed.pop(0)
            self.counts[name] = self.counts.get(name, 0) + 1
            self._queue.append((name, sample))
        for c in self.components:
            if c.period:
                due = self._ticks[id(c)]
                if due is None or t >= due - 1e-9:
                    self._ticks[id(c)] = t + c.period
                    self._publish(c, c.tick(t))
        self._deliver(t)
        return t

    def run(self, until=None, stop=None):
        """Spin until ``stop()`` is true or time ``until`` [s]; return the end time."""
        if self.t is None:
            self.start()
        while (until is None or self.t < until - 1e-9) and not (stop and stop()):
            self.spin_once()
        return self.t
