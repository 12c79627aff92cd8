"""The DrainingExecutor: all queued messages of a ready subscription per wake, timers, the
parameter services, and a clean end on shutdown (in one process, a context of its own)."""

import threading
import time

import pytest

pytestmark = pytest.mark.ros


@pytest.fixture()
def context():
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    from quad_emergency.ros.domain import reserve_domain_id
    domain, lock = reserve_domain_id()
    ctx = Context()
    rclpy.init(args=[], context=ctx, domain_id=domain,
               signal_handler_options=SignalHandlerOptions.NO)
    yield ctx
    rclpy.try_shutdown(context=ctx)
    lock.release()


def test_one_wake_handles_every_queued_message_in_order(context):
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Int32
    from quad_emergency.ros.executor import DrainingExecutor
    sub_node = Node('sub', context=context)
    pub_node = Node('pub', context=context)
    got = []
    sub_node.create_subscription(Int32, '/n', lambda m: got.append(m.data), QoSProfile(depth=20))
    pub = pub_node.create_publisher(Int32, '/n', QoSProfile(depth=20))
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() < 1:
        assert time.monotonic() < deadline, 'no match'
        time.sleep(0.01)
    executor = DrainingExecutor(context=context)
    executor.add_node(sub_node)
    for i in range(10):
        pub.publish(Int32(data=i))
    deadline = time.monotonic() + 10.0
    wakes = 0
    while len(got) < 10 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.5)
        wakes += 1
    assert got == list(range(10))
    assert wakes < 10                  # drained, not one message per wake
    executor.shutdown()
    sub_node.destroy_node()
    pub_node.destroy_node()


def test_timers_run_and_shutdown_from_another_thread_ends_the_spin(context):
    from rclpy.node import Node
    from quad_emergency.ros.executor import DrainingExecutor
    node = Node('timed', context=context)
    ticks = []
    node.create_timer(0.01, lambda: ticks.append(time.monotonic()))
    executor = DrainingExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    deadline = time.monotonic() + 10.0
    while len(ticks) < 5 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert len(ticks) >= 5
    later = node.create_timer(0.01, lambda: ticks.append(-1.0))     # added while spinning
    deadline = time.monotonic() + 10.0
    while -1.0 not in ticks and time.monotonic() < deadline:
        time.sleep(0.01)
    assert -1.0 in ticks, 'a timer created while spinning never ran'
    node.destroy_timer(later)
    executor.shutdown()
    spinner.join(5.0)
    assert not spinner.is_alive()
    node.destroy_node()


def test_a_node_refuses_a_client(context):
    from rclpy.node import Node
    from std_srvs.srv import Trigger
    from quad_emergency.ros.executor import DrainingExecutor
    node = Node('asker', context=context)
    node.create_client(Trigger, '/x')
    executor = DrainingExecutor(context=context)
    executor.add_node(node)
    with pytest.raises(RuntimeError, match='clients'):
        executor.spin_once(timeout_sec=0.0)
    executor.shutdown()
    node.destroy_node()


def _matched(publisher, count=1, timeout=10.0):
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() < count:
        assert time.monotonic() < deadline, 'no match'
        time.sleep(0.01)


def test_entities_created_or_destroyed_while_spinning_are_taken_into_account(context):
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Int32
    from quad_emergency.ros.executor import DrainingExecutor
    node = Node('changing', context=context)
    pub_node = Node('feeder', context=context)
    first, second = [], []
    sub = node.create_subscription(Int32, '/a', lambda m: first.append(m.data),
                                   QoSProfile(depth=10))
    pub = pub_node.create_publisher(Int32, '/a', QoSProfile(depth=10))
    _matched(pub)
    executor = DrainingExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()

    def wait_until(predicate, what):
        deadline = time.monotonic() + 10.0
        while not predicate():
            assert time.monotonic() < deadline, what
            time.sleep(0.01)

    pub.publish(Int32(data=1))
    wait_until(lambda: first == [1], 'the first subscription got nothing')
    node.destroy_subscription(sub)                  # the executor re-gathers on the wake
    later = node.create_subscription(Int32, '/a', lambda m: second.append(m.data),
                                     QoSProfile(depth=10))
    _matched(pub)
    wait_until(lambda: later.handle.pointer in executor._sub_by_pointer, 'not re-gathered')
    pub.publish(Int32(data=2))
    wait_until(lambda: second == [2], 'a subscription created while spinning got nothing')
    assert first == [1]                              # the destroyed one is no longer served
    executor.shutdown()
    spinner.join(5.0)
    node.destroy_node()
    pub_node.destroy_node()


def test_a_subscription_destroyed_between_two_waits_on_the_spinning_thread(context):
    """As the simulator does with /diagnostics once the graph is wired: destroyed on the
    spinning thread, after a wait that gathered its QoS events; the next wait (housekeeping
    due) must not add them again (rclpy: InvalidHandle, destruction was requested)."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Int32
    from quad_emergency.ros.executor import DrainingExecutor
    node = Node('one_thread', context=context)
    kept = node.create_subscription(Int32, '/kept', lambda m: None, QoSProfile(depth=1))
    gone = node.create_subscription(Int32, '/gone', lambda m: None, QoSProfile(depth=1))
    executor = DrainingExecutor(context=context, housekeeping_period=0.01)
    executor.add_node(node)
    for _ in range(3):                                # gathers both, with their QoS events,
        executor.spin_once(timeout_sec=0.02)          # and handles the wake of add_node
    assert not executor._rescan
    node.destroy_subscription(gone)
    time.sleep(0.02)                                  # the housekeeping is due again
    for _ in range(3):
        executor.spin_once(timeout_sec=0.02)
    assert list(executor._sub_by_pointer.values()) == [kept]
    executor.shutdown()
    node.destroy_node()


def test_parameter_services_answer_within_the_housekeeping_period(context):
    from rcl_interfaces.srv import GetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from quad_emergency.ros.executor import DrainingExecutor
    node = Node('served', context=context)
    node.declare_parameter('answer', 42)
    asker = Node('asker', context=context)
    client = asker.create_client(GetParameters, '/served/get_parameters')
    executor = DrainingExecutor(context=context, housekeeping_period=0.2)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    assert client.wait_for_service(timeout_sec=10.0)
    asking = SingleThreadedExecutor(context=context)
    asking.add_node(asker)
    for _ in range(3):
        began = time.monotonic()
        future = client.call_async(GetParameters.Request(names=['answer']))
        asking.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done(), 'the parameter service did not answer'
        assert future.result().values[0].integer_value == 42
        assert time.monotonic() - began < 5.0
    executor.shutdown()
    spinner.join(5.0)
    asking.shutdown()
    asker.destroy_node()
    node.destroy_node()


def test_housekeeping_period_must_be_positive(context):
    from quad_emergency.ros.executor import DrainingExecutor
    with pytest.raises(ValueError, match='housekeeping_period must be > 0 s, got 0'):
        DrainingExecutor(context=context, housekeeping_period=0)
