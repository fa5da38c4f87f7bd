"""
The spin loop of sim_node: the command subscriptions taken directly, the rest by the executor.

``Executor.spin_once`` gathers every entity of the node each time, enters each, builds a wait
set (and a timeout timer) and yields one callback: at 1 kHz that was most of the node's
CPU.  This loop keeps the list of entities and, each iteration, waits in one wait set of
the subscriptions, services, clients and timers until the tick is due (``Ticker``), takes
the commands itself and calls the subscriptions' callbacks, then the tick.  The executor
runs (``spin_once(timeout_sec=0)``) only when a service, client or timer of the node is
ready, and every ``EXECUTOR_PERIOD`` wall seconds for the rest (QoS events, guard
conditions: a wait here would take their trigger from the executor).  Entities the node
makes while the loop runs join its wait set at the next of those turns.

A plant whose commands only matter at its next tick sleeps (``time.sleep``) instead: the
wait set's wake-up costs about 50 us of CPU on this VM, a sleep's 20 to 30 us (a fifth of
a 5 kHz tick).  It looks at its services, clients and timers every ``POLL_PERIOD`` then (a
wait of none), so a service call is answered up to that much later.
"""
from contextlib import ExitStack
import time

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

EXECUTOR_PERIOD = 0.1         # [wall s]; also how late a signal is seen while paused
POLL_PERIOD = 0.01            # [wall s]; how late a service is seen while the loop sleeps
MAX_TAKEN = 100               # messages taken from a subscription in one go


def spin(node, executor, ticker, on_tick, stopping, wake_on_messages=lambda: True):
    """
    Run ``node`` (added to ``executor``) until ``stopping()``.

    ``on_tick()`` is called when ``ticker`` is due, the executor for the node's services,
    clients and timers, each subscription's callback on its messages: as they arrive if
    ``wake_on_messages()``, else just before the next tick (the loop sleeps through their
    arrivals and sees services, clients and timers every ``POLL_PERIOD``).
    """
    with _Entities(node) as ents:
        next_executor = next_poll = time.monotonic()
        while not stopping():
            now = time.monotonic()
            timeout = ticker.timeout(now)
            timeout = min(max(0.0, next_executor - now),
                          EXECUTOR_PERIOD if timeout is None else timeout)
            wake = wake_on_messages()
            if not wake:
                timeout = min(timeout, max(0.0, next_poll - now))
            ready = ents.wait(timeout, wake)
            now = time.monotonic()
            if not wake and now >= next_poll:
                ready += ents.poll()
                next_poll = now + POLL_PERIOD
            if ready or now >= next_executor:
                for _ in range(ready or 1):
                    executor.spin_once(timeout_sec=0)
                next_executor = now + EXECUTOR_PERIOD
                ents.refresh()
            if ticker.due(time.monotonic()):
                on_tick()


class _Entities:
    """The node's subscriptions, services, clients and timers, held in use, and a wait set."""

    KINDS = ('subscriptions', 'services', 'clients', 'timers')

    def __init__(self, node):
        self._node = node
        self._held = None

    def __enter__(self):
        self.refresh()
        return self

    def __exit__(self, *exc):
        self._held.close()

    def refresh(self):
        """Take up the node's current entities if they changed (in use: a destroy waits)."""
        now = tuple(tuple(getattr(self._node, k)) for k in self.KINDS)
        if self._held is not None and now == (self.subs, self.services, self.clients,
                                              self.timers):
            return
        held = ExitStack()
        for e in (e for kind in now for e in kind):
            held.enter_context(e.handle)
        held.enter_context(self._node.context.handle)
        if self._held is not None:
            self._held.close()
        self._held = held
        self.subs, self.services, self.clients, self.timers = now
        self._ws = _rclpy.WaitSet(len(self.subs), 0, len(self.timers), len(self.clients),
                                  len(self.services), 0, self._node.context.handle)

    def wait(self, timeout, on_arrival):
        """
        Wait up to ``timeout`` [s]; take the messages of the subscriptions that have some.

        With ``on_arrival`` in the wait set of all, returning how many services, clients
        and timers are ready (for the executor); without, asleep (0 ready: see ``poll``),
        then taking from each subscription.
        """
        if not on_arrival:
            if timeout > 0:               # a sleep of 0 yields the CPU to whoever waits
                time.sleep(timeout)
            for s in self.subs:
                _take(s)
            return 0
        if not (self.subs or self.services or self.clients or self.timers):
            time.sleep(timeout)                          # rcl refuses an empty wait set
            return 0
        ws = self._fill(self.subs)
        ws.wait(int(timeout * 1e9))
        for i, s in enumerate(self.subs):
            if ws.is_ready('subscription', i):
                _take(s)
        return self._ready(ws)

    def poll(self):
        """Return how many services, clients and timers are ready now (no wait)."""
        if not (self.services or self.clients or self.timers):
            return 0
        ws = self._fill(())
        ws.wait(0)
        return self._ready(ws)

    def _fill(self, subs):
        ws = self._ws
        ws.clear_entities()
        for s in subs:
            ws.add_subscription(s.handle)
        for s in self.services:
            ws.add_service(s.handle)
        for c in self.clients:
            ws.add_client(c.handle)
        for t in self.timers:
            ws.add_timer(t.handle)
        return ws

    @staticmethod
    def _ready(ws):
        return sum(len(ws.get_ready_entities(k)) for k in ('service', 'client', 'timer'))


def _take(sub):
    """Take the messages waiting at ``sub`` (up to MAX_TAKEN) and call its callback on each."""
    for _ in range(MAX_TAKEN):
        got = sub.handle.take_message(sub.msg_type, sub.raw)
        if got is None:
            return
        sub.callback(got[0])
