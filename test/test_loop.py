"""
sim_node's spin loop (loop.py), in one process over DDS: each entity reaches its callback.

The executor's periodic turn is switched off, so a service or timer answered here was seen
ready in the loop's own wait set.
"""
import sys
import threading
import time

from dogclutch_ros import loop
from dogclutch_ros.pacer import Ticker
import pytest


@pytest.fixture
def nodes(ros, monkeypatch):
    """Return a plant and a peer node (spun in a thread); the executor's turn off."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    monkeypatch.setattr(loop, 'EXECUTOR_PERIOD', 1e6)
    plant, peer = rclpy.create_node('loop_plant'), rclpy.create_node('loop_peer')
    peer_exec = SingleThreadedExecutor()
    peer_exec.add_node(peer)
    threading.Thread(target=peer_exec.spin, daemon=True).start()
    yield plant, peer
    peer_exec.shutdown()
    plant.destroy_node()
    peer.destroy_node()


def run(plant, on_tick, done, what, wake=True):
    """Spin ``plant`` in the loop at 1 kHz until ``done()``; fail after 60 s with ``what()``."""
    from rclpy.executors import SingleThreadedExecutor
    give_up = time.monotonic() + 60

    def stopping():
        if time.monotonic() > give_up:
            pytest.fail(f'loop stuck: {what()}')
        return done()
    executor = SingleThreadedExecutor()
    executor.add_node(plant)
    try:
        loop.spin(plant, executor, Ticker(1e-3, time.monotonic()), on_tick, stopping,
                  lambda: wake)
    finally:
        executor.shutdown()


@pytest.mark.parametrize('wake', [True, False], ids=['on arrival', 'before the tick'])
def test_commands_are_taken_by_the_loop_and_services_answered(nodes, wake):
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger
    plant, peer = nodes
    got, callers, ticks, answers = [], set(), [0], []

    def on_msg(m):
        got.append(m.data)
        callers.add(sys._getframe(1).f_code.co_name)    # not through the executor
    plant.create_subscription(Float64, 'loop_x', on_msg, 100)

    def serve(request, response):
        response.success, response.message = True, f'served at tick {ticks[0]}'
        return response
    plant.create_service(Trigger, 'loop_srv', serve)
    pub = peer.create_publisher(Float64, 'loop_x', 100)
    cli = peer.create_client(Trigger, 'loop_srv')

    def on_tick():
        ticks[0] += 1
        pub.publish(Float64(data=float(ticks[0])))
        if not answers and cli.service_is_ready():
            answers.append(cli.call_async(Trigger.Request()))
    run(plant, on_tick, lambda: len(got) >= 50 and answers and answers[0].done(),
        lambda: f'{len(got)} messages, {answers}', wake)
    assert got == sorted(set(got)) and callers == {'_take'}     # each once, in order
    assert answers[0].result().success and ticks[0] >= 50


@pytest.mark.parametrize('wake', [True, False], ids=['on arrival', 'before the tick'])
def test_a_timer_of_the_node_runs(nodes, wake):
    plant, _ = nodes
    calls, ticks = [], [0]
    plant.create_timer(0.02, lambda: calls.append(ticks[0]))
    run(plant, lambda: ticks.__setitem__(0, ticks[0] + 1), lambda: len(calls) >= 3,
        lambda: f'{len(calls)} timer calls in {ticks[0]} ticks', wake)
    assert calls == sorted(calls) and ticks[0] >= calls[-1]


@pytest.mark.parametrize('wake', [True, False], ids=['on arrival', 'before the tick'])
def test_a_client_of_the_node_gets_its_response(nodes, wake):
    from std_srvs.srv import Trigger
    plant, peer = nodes
    peer.create_service(Trigger, 'loop_peer_srv',
                        lambda q, r: Trigger.Response(success=True, message='from the peer'))
    cli = plant.create_client(Trigger, 'loop_peer_srv')
    calls = []

    def on_tick():
        if not calls and cli.service_is_ready():
            calls.append(cli.call_async(Trigger.Request()))
    run(plant, on_tick, lambda: calls and calls[0].done(), lambda: f'{calls}', wake)
    assert calls[0].result().message == 'from the peer'


def test_a_subscription_made_while_the_loop_runs_joins_it(nodes, monkeypatch):
    from std_msgs.msg import Float64
    monkeypatch.setattr(loop, 'EXECUTOR_PERIOD', 0.05)     # the turns that take it up
    plant, peer = nodes
    got, callers, ticks = [], set(), [0]
    pub = peer.create_publisher(Float64, 'loop_late', 100)

    def on_msg(m):
        got.append(m.data)
        callers.add(sys._getframe(1).f_code.co_name)

    def on_tick():
        ticks[0] += 1
        if ticks[0] == 5:
            plant.create_subscription(Float64, 'loop_late', on_msg, 100)
        pub.publish(Float64(data=float(ticks[0])))
    run(plant, on_tick, lambda: '_take' in callers and len(got) >= 50,
        lambda: f'{len(got)} messages from {callers}')
    assert got == sorted(set(got))
