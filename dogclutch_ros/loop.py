"""
The spin loop of sim_node: the command subscriptions taken directly, the rest by the executor.

``Executor.spin_once`` gathers every entity of the node each time, enters each, builds a wait
set (and a timeout timer) and yields one callback: at 1 kHz that was most of the node's
CPU.  This loop builds the list of entities once and, each iteration, waits in one wait set
of the subscriptions, services and timers until the tick is due (``Ticker``), takes the
commands itself and calls the subscriptions' callbacks, then the tick.  The executor runs
(``spin_once(timeout_sec=0)``) only when a service or timer of the node is ready, and every
``EXECUTOR_PERIOD`` wall seconds for the rest (QoS events, the executor's guard).

The node's entities are the ones it has when the loop starts.
"""
from contextlib import ExitStack
import time

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

EXECUTOR_PERIOD = 0.1         # [wall s]; also how late a signal is seen while paused
MAX_TAKEN = 100               # messages taken from a subscription in one go


def spin(node, executor, ticker, on_tick, stopping, wake_on_messages=lambda: True):
    """
    Run ``node`` (added to ``executor``) until ``stopping()``.

    ``on_tick()`` is called when ``ticker`` is due, the executor for the node's services and
    timers, each subscription's callback on its messages: as they arrive if
    ``wake_on_messages()``, else just before the next tick.  A wake-up costs about 40 us of
    CPU on this VM, so a plant whose commands only matter at its next tick sleeps through
    their arrivals.
    """
    subs = list(node.subscriptions)
    services = list(node.services)
    timers = list(node.timers)
    with ExitStack() as held:          # in use: a destroy waits until the loop ends
        for e in (*subs, *services, *timers):
            held.enter_context(e.handle)
        held.enter_context(node.context.handle)
        ws = _rclpy.WaitSet(len(subs), 0, len(timers), 0, len(services), 0,
                            node.context.handle)
        next_executor = time.monotonic()
        while not stopping():
            now = time.monotonic()
            timeout = ticker.timeout(now)
            timeout = min(max(0.0, next_executor - now),
                          EXECUTOR_PERIOD if timeout is None else timeout)
            on_arrival = wake_on_messages()
            ws.clear_entities()
            if on_arrival:
                for s in subs:
                    ws.add_subscription(s.handle)
            for s in services:
                ws.add_service(s.handle)
            for t in timers:
                ws.add_timer(t.handle)
            if on_arrival or services or timers:
                ws.wait(int(timeout * 1e9))
            else:
                time.sleep(timeout)
            for i, s in enumerate(subs):
                if not on_arrival or ws.is_ready('subscription', i):
                    _take(s)
            now = time.monotonic()
            ready = len(ws.get_ready_entities('service')) + \
                len(ws.get_ready_entities('timer'))
            if ready or now >= next_executor:
                for _ in range(ready or 1):
                    executor.spin_once(timeout_sec=0)
                next_executor = now + EXECUTOR_PERIOD
            if ticker.due(time.monotonic()):
                on_tick()


def _take(sub):
    """Take the messages waiting at ``sub`` (up to MAX_TAKEN) and call its callback on each."""
    for _ in range(MAX_TAKEN):
        got = sub.handle.take_message(sub.msg_type, sub.raw)
        if got is None:
            return
        sub.callback(got[0])
