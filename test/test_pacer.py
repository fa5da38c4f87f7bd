"""The pacer of sim_node, without ROS: period, budget, due and late ticks, skipped periods."""
import math

from dogclutch_ros import diagnostics
from dogclutch_ros.pacer import Due, FAR_BEHIND, Pacer, Ticker
import pytest


def test_real_time_ticks_are_due_on_the_wall_clock():
    p = Pacer(1e-3, 1.0)
    assert p.period == 1e-3 and p.budget == 1e-3 and not p.anchored
    p.anchor(100.0, 0)
    assert p.due(100.0005, 0) == Due(0)                 # not yet
    assert p.due(100.0015, 0) == Due(1)
    assert p.due(100.0035, 1) == Due(2, late=1)         # one started a period late
    assert Pacer(1e-3, 10.0).period == 1e-4             # ten times faster


def test_far_behind_starts_again_from_now_and_skips_the_periods():
    p = Pacer(1e-3, 1.0)
    p.anchor(0.0, 0)
    due = p.due(1.0, 0)                                 # a second stalled: 1000 ticks
    assert due == Due(1, late=0, skipped=999) and 1000 > FAR_BEHIND
    # the one tick run at 1.0 was the one due then; the next is due a period on
    assert p.due(1.0005, 1) == Due(0) and p.due(1.0015, 1) == Due(1)


def run_slow_plant(work, calls, dt=1e-3):
    """
    Run sim_node's real-time loop on a fake clock: each tick's work takes ``work`` periods.

    Return (the node's stats, ticks run, re-anchorings, the lag [periods] of simulated time
    behind the wall clock once the last call's ticks are run).
    """
    p, now, ticks, anchors = Pacer(dt, 1.0), 0.0, 0, 0
    p.anchor(now, 0)
    st = diagnostics.new_stats(now)
    for _ in range(calls):
        now = (math.floor(now / dt + 1e-6) + 1 + 1e-6) * dt    # the timer: the next boundary
        due = p.due(now, ticks)
        diagnostics.paced(st, due, ticks * dt)
        anchors += due.skipped > 0
        lag = now / dt - ticks - due.ticks
        for _ in range(due.ticks):
            ticks += 1
            now += work * dt
    return st, ticks, anchors, lag


@pytest.mark.parametrize('work', [0.5, 1.5, 3.0, 60.0])
def test_late_ticks_and_skipped_periods_account_for_the_lag(work):
    st, ticks, anchors, lag = run_slow_plant(work, 300)
    assert st['late'] <= ticks                          # each late tick was run (caught up)
    # simulated time lags the wall clock by the periods skipped (and by less than a period
    # at each restart of the pace, which starts from the call, not from a period boundary)
    assert -1 < lag - st['skipped'] < anchors + 1
    if work <= 1.0:
        assert st['late'] == st['skipped'] == 0
    else:                                  # too slow: behind for good, so it skips
        assert st['skipped'] > 0 and lag > FAR_BEHIND


def test_the_diagnostics_name_late_ticks_and_skipped_periods_apart():
    from collections import namedtuple
    st = run_slow_plant(3.0, 300)[0]
    msg = diagnostics.status(
        st, 1.0, name='/sim_node', state=namedtuple('S', 't loc')(0.2, 1), paused=False,
        command_stale=False, fault=None, bag=None, gate=None, gc_s=0.0,
        started=0.0).status[0]
    values = {kv.key: kv.value for kv in msg.values}
    assert values['late_ticks'] == str(st['late'])
    assert values['skipped_periods'] == str(st['skipped'])
    assert f'{st["late"]} ticks started more than a period late (caught up)' in msg.message
    assert f'{st["skipped"]} tick periods skipped' in msg.message


def test_as_fast_as_possible_has_no_budget():
    assert Pacer(1e-3, 0.0).budget == math.inf and Pacer(1e-3, 0.0).period == 1e-3
    assert Pacer(1e-3, 0.0, lockstep_timeout=0.5).period == 0.05    # notices a timeout
    assert Pacer(1e-3, 0.0, lockstep_timeout=5.0).period == 0.1


def test_the_ticker_calls_on_period_boundaries_without_piling_up():
    t = Ticker(1e-3, 10.0)
    assert t.running and not t.due(10.0005)
    assert 0.0004 < t.timeout(10.0005) <= 0.0005 + 2 * Ticker.SLACK
    assert t.due(10.0011) and not t.due(10.0012)        # called: the next at 10.002
    assert t.due(10.0057)                               # late by 3.7 periods: one call
    assert not t.due(10.0059) and t.due(10.0061)        # then on the grid again (10.006)


def test_a_cancelled_ticker_is_never_due_until_reset():
    t = Ticker(0.1, 0.0, running=False)
    assert not t.running and t.timeout(5.0) is None and not t.due(5.0)
    t.align(5.0)                                        # aligning does not start it
    assert not t.running
    t.reset(5.0)
    assert t.due(5.1 + 2 * Ticker.SLACK)
    t.align(7.0)                                        # the pacer's anchor: from 7.0
    assert not t.due(7.05) and t.due(7.1 + 2 * Ticker.SLACK)
    t.cancel()
    assert t.timeout(8.0) is None and not t.due(9.0)
