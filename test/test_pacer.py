"""The pacer of sim_node, without ROS: period, budget, due and late ticks."""
import math

from dogclutch_ros.pacer import FAR_BEHIND, Pacer, Ticker


def test_real_time_ticks_are_due_on_the_wall_clock():
    p = Pacer(1e-3, 1.0)
    assert p.period == 1e-3 and p.budget == 1e-3 and not p.anchored
    p.anchor(100.0, 0)
    assert p.due(100.0005, 0) == (0, 0)                 # not yet
    assert p.due(100.0015, 0) == (1, 0)
    assert p.due(100.0035, 1) == (2, 1)                 # one started a period late
    assert Pacer(1e-3, 10.0).period == 1e-4             # ten times faster


def test_far_behind_starts_again_from_now():
    p = Pacer(1e-3, 1.0)
    p.anchor(0.0, 0)
    n, late = p.due(1.0, 0)                             # a second stalled: 1000 ticks
    assert (n, late) == (1, 999) and 1000 > FAR_BEHIND
    # anchored at 1.0 with tick 0; the one due tick done, the next is due a period on
    assert p.due(1.0015, 1) == (0, 0) and p.due(1.0025, 1) == (1, 0)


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
