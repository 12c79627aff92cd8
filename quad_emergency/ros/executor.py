"""A single-threaded rclpy executor that drains every ready subscription at each wake.

rclpy's :class:`~rclpy.executors.SingleThreadedExecutor` rebuilds its wait set in Python (every
entity of every node gathered, its handle entered, a new ``WaitSet`` allocated) and, per wake,
takes one message per ready subscription, each through a task and a coroutine. At the rates of
the vehicle boundary (1 kHz IMU and ESC telemetry, 500 Hz odometry, commands and /clock) that is
most of a node's CPU: about 0.2 ms per message here (docs/ros.md "Measured").

:class:`DrainingExecutor` keeps one wait set while the nodes' entities stay the same (it is
rebuilt when a node adds or removes a subscription, timer, guard condition or waitable) and,
when a subscription is ready, takes and handles *every* message queued there before waiting
again. Callbacks run on the spinning thread, one at a time, in the order: guard conditions,
timers, services (the parameter services every node has), subscriptions (each drained in
arrival order), waitables (QoS events). Coroutine callbacks and clients are not supported (no
node here uses them): a node with a client is refused.

Per wake the executor does as little as it can: the nodes' entities are gathered again only
after its guard condition fired (rclpy triggers it on every create, destroy, add_node and
remove_node), and the parameter services and the QoS-event waitables (incompatible QoS or
type: rare, never on the control path) join the wait set only every
:attr:`~DrainingExecutor.housekeeping_period` [s] of wall time (so a parameter request waits
at most that long). Measured (one raw JointState subscriber at 1 kHz, a message per wake): about
70 us of the spinning thread per wake before, docs/ros.md "Measured" gives today's figure.

The messages of one subscription stay in order; across subscriptions a burst is handled topic
by topic, as rclpy does per wake. Shutdown: rclpy's SIGINT handler shuts the context down and
wakes the wait (the signal guard condition), :meth:`spin` then raises
``ExternalShutdownException`` exactly like rclpy's executors.
"""

from contextlib import ExitStack
import inspect
import time

from rclpy.executors import Executor, ExternalShutdownException, ShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription


class DrainingExecutor(Executor):
    """Single-threaded executor: one cached wait set, ready subscriptions drained per wake.

    Parameters
    ----------
    context : rclpy.context.Context, optional
        Default: rclpy's default context.
    housekeeping_period : float, optional
        [s] of wall time between two waits that include the services and waitables.
    """

    housekeeping_period = 0.05

    def __init__(self, *, context=None, housekeeping_period=housekeeping_period):
        super().__init__(context=context)
        if not housekeeping_period > 0.0:
            raise ValueError(f'housekeeping_period must be > 0 s, got {housekeeping_period!r}')
        self.housekeeping_period = float(housekeeping_period)
        self._next_housekeeping = -float('inf')
        self._rescan = True                # gather the entities again before the next wait
        self._key = None
        self._stack = None
        self._wait_set = None
        self._subs = self._timers = self._guards = self._waitables = self._services = ()

    # -- the wait set -------------------------------------------------------------------------
    def _entities(self):
        nodes = self.get_nodes()
        for node in nodes:
            if next(iter(node.clients), None) is not None:
                raise RuntimeError(f'{type(self).__name__}: node {node.get_name()} has '
                                   f'clients, which it does not serve')
        subs = tuple(s for n in nodes for s in n.subscriptions)
        services = tuple(s for n in nodes for s in n.services)
        timers = tuple(t for n in nodes for t in n.timers)
        guards = tuple(g for n in nodes for g in n.guards) + (self._guard, self._sigint_gc)
        waitables = tuple(w for n in nodes for w in n.waitables)
        return subs, timers, guards, waitables, services

    def _rebuild(self, entities):
        self._release()
        subs, timers, guards, waitables, services = entities
        stack = ExitStack()
        try:
            for entity in subs + timers + guards + services:
                stack.enter_context(entity.handle)
            counts = [len(subs), len(guards), len(timers), 0, len(services), 0]
            for waitable in waitables:
                stack.enter_context(waitable)
                n = waitable.get_num_entities()
                counts[0] += n.num_subscriptions
                counts[1] += n.num_guard_conditions
                counts[2] += n.num_timers
                counts[3] += n.num_clients
                counts[4] += n.num_services
                counts[5] += n.num_events
            stack.enter_context(self._context.handle)
            self._wait_set = _rclpy.WaitSet(*counts, self._context.handle)
        except BaseException:
            stack.close()
            raise
        self._stack = stack
        self._subs, self._timers, self._guards, self._waitables, self._services = entities
        self._service_by_pointer = {s.handle.pointer: s for s in services}
        self._sub_by_pointer = {s.handle.pointer: s for s in subs}
        self._timer_by_pointer = {t.handle.pointer: t for t in timers}
        self._guard_by_pointer = {g.handle.pointer: g for g in guards}
        self._message_only = {s.handle.pointer: s._callback_type is
                              Subscription.CallbackType.MessageOnly for s in subs}

    def _release(self):
        if self._stack is not None:
            self._stack.close()
        self._stack = self._wait_set = None

    def wake(self):
        """Gather the entities again before the next wait, and end the current one.

        rclpy calls it on every create and destroy of a node's entity. The flag matters when
        that happens on the spinning thread, between two waits (a callback destroying a
        subscription): the next wait must not add the destroyed entity's QoS events.
        """
        self._rescan = True
        super().wake()

    # -- spinning -----------------------------------------------------------------------------
    def spin(self):
        """Handle callbacks until the context shuts down or :meth:`shutdown` is called."""
        try:
            while self._context.ok() and not self._is_shutdown:
                self.spin_once()
        finally:
            self._release()

    def spin_once(self, timeout_sec=None):
        """Wait once (``timeout_sec`` [s]; None or < 0: forever) and handle what is ready.

        Without a timeout, or with one beyond the next housekeeping, the wait also ends at the
        housekeeping (so a call may return having handled nothing). Returns at once after
        :meth:`shutdown` (from any thread), as rclpy's executors do.

        Raises
        ------
        ExternalShutdownException
            If the context was shut down (rclpy's SIGINT handler, ``rclpy.shutdown``).
        """
        try:
            self._spin_once(timeout_sec)
        except ShutdownException:
            pass

    def _spin_once(self, timeout_sec):
        if self._is_shutdown:
            raise ShutdownException()
        if self._rescan or self._wait_set is None:
            entities = self._entities()
            key = tuple(tuple(map(id, group)) for group in entities)
            if key != self._key or self._wait_set is None:
                self._rebuild(entities)
                self._key = key
            self._rescan = False
        ws = self._wait_set
        ws.clear_entities()
        for sub in self._subs:
            ws.add_subscription(sub.handle)
        for timer in self._timers:
            ws.add_timer(timer.handle)
        for guard in self._guards:
            ws.add_guard_condition(guard.handle)
        now = time.monotonic()
        housekeeping = now >= self._next_housekeeping
        if housekeeping:
            self._next_housekeeping = now + self.housekeeping_period
            for service in self._services:
                ws.add_service(service.handle)
            for waitable in self._waitables:
                waitable.add_to_wait_set(ws)
        timeout = max(0.0, self._next_housekeeping - now)
        if timeout_sec is not None and 0 <= timeout_sec < timeout:
            timeout = timeout_sec
        ws.wait(int(timeout * 1e9))
        if self._is_shutdown:
            raise ShutdownException()
        if not self._context.ok():
            raise ExternalShutdownException()
        for pointer in ws.get_ready_entities('guard_condition'):
            guard = self._guard_by_pointer.get(pointer)
            if guard is self._guard:
                self._rescan = True        # an entity was created or destroyed, or a wake()
            elif guard is not None and guard.callback is not None:
                guard.callback()
        for pointer in ws.get_ready_entities('timer'):
            timer = self._timer_by_pointer.get(pointer)
            if timer is not None:
                timer.handle.call_timer()
                timer.callback()
        if housekeeping:
            for pointer in ws.get_ready_entities('service'):
                service = self._service_by_pointer.get(pointer)
                if service is not None:
                    _serve(service)
        for pointer in ws.get_ready_entities('subscription'):
            sub = self._sub_by_pointer.get(pointer)
            if sub is None:
                continue
            message_only = self._message_only[pointer]
            take, msg_type, raw, callback = (sub.handle.take_message, sub.msg_type, sub.raw,
                                             sub.callback)
            while True:
                taken = take(msg_type, raw)
                if taken is None:
                    break
                if message_only:
                    callback(taken[0])
                else:
                    callback(*taken)
        if housekeeping:
            for waitable in self._waitables:
                if waitable.is_ready(ws):
                    _run(waitable.execute(waitable.take_data()))


def _serve(service):
    """Answer the requests waiting at a service (a parameter service: synchronous)."""
    while True:
        request, header = service.handle.service_take_request(service.srv_type.Request)
        if header is None:
            return
        response = service.callback(request, service.srv_type.Response())
        service.send_response(response, header)


def _run(coroutine):
    """Run a waitable's ``execute`` coroutine to its end (they do not await anything real)."""
    if not inspect.iscoroutine(coroutine):
        return
    try:
        while True:
            coroutine.send(None)
    except StopIteration:
        pass


__all__ = ['DrainingExecutor']
