"""
A blocked shift ends once the face is at rest, not at the first touch (dogclutch simulate).

At dw0 = 0 the face sticks as it is met (g1): the run used to end there, before the impact's
peak and dissipation, while the figures went on to the tick's end.
"""
from conftest import case_params
from dogclutch_ros import report
from dogclutch_ros.core import automaton as ha
import pytest


def blocked_run(dw0_rpm):
    """Return the summary of `dogclutch simulate` on the default with dw0 [rpm]."""
    sim, tr, _ = report.simulate(case_params('default', dw0_rpm=dw0_rpm))
    return sim, report.summary(sim, tr)


@pytest.mark.parametrize('dw0_rpm', [0.0, 0.01])
def test_blocked_at_rest_after_the_face_impact(dw0_rpm):
    sim, summ = blocked_run(dw0_rpm)
    assert summ['outcome'] == 'blocked' and sim.blocked
    assert ha.at_rest(sim.state, sim.p, sim.u) and sim.state.dw == 0.0
    g1 = [t['t'] for t in summ['transitions'] if t['guard'] == 1]
    assert summ['t_end'] > g1[-1] + 1e-4               # past the last impact's bounce
    assert summ['peak_face_force_N'] > 1e5              # the impact is in the figures
    # location times and phase times cover the same run
    fig, tl = summ['figures'], summ['time_in_location_s']
    assert tl['l2'] == pytest.approx(fig['t_face_s'], abs=1e-12)
    assert tl['l1'] == pytest.approx(fig['t_travel_s'] + fig['t_overlap_s'], abs=1e-12)
    assert sum(tl.values()) == pytest.approx(summ['t_end'], abs=1e-12)
    text = report.human(summ)
    assert f"l2 {tl['l2']:.4f} s" in text and f"face {tl['l2']:.4f} s" in text


def test_a_tiny_mismatch_blocks_as_none_does():
    a, b = blocked_run(0.0)[1], blocked_run(0.01)[1]
    assert a['t_end'] == b['t_end']
    assert [t['guard'] for t in a['transitions']] == [t['guard'] for t in b['transitions']]
    assert a['peak_face_force_N'] == pytest.approx(b['peak_face_force_N'], rel=0.02)
    fa, fb = a['figures'], b['figures']
    assert fa['energy_dissipated_J'] == pytest.approx(fb['energy_dissipated_J'], rel=0.02)
    assert fa['face_impulse_sum_Ns'] == pytest.approx(fb['face_impulse_sum_Ns'], rel=0.02)
