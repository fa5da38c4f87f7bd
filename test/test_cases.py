"""The paper's three cases (section 5): sequence of locations and guards, and outcome."""
from dogclutch_ros.core import L1, L2, L3, L4, Simulator


def guards(p):
    sim = Simulator(p)
    tr = sim.run(p.t_end)
    return sim, tr, [t.guard for t in tr]


def assert_side_impacts_alternate(tr):
    """After the first side impact: l1 <-> l3 only, via g2/g3 in and g7 out."""
    first = next(i for i, t in enumerate(tr) if t.dst == L3)
    for t in tr[first:-1]:
        assert (t.src, t.dst, t.guard) in ((L1, L3, 2), (L1, L3, 3), (L3, L1, 7))


def test_case1_face_impact_then_side_impacts_then_engaged(case):
    sim, tr, g = guards(case('case1'))
    assert tr[0].guard == 1 and (tr[0].src, tr[0].dst) == (L1, L2)
    i6 = g.index(6)                                  # the gap arrives under the tooth
    assert set(g[:i6]) <= {1, 8}                     # face impact (and unilateral bounces)
    assert g[i6 + 1] == 2                            # flies in, then hits the leading flank
    assert_side_impacts_alternate(tr[i6 + 1:])
    assert g[-1] == 10 and sim.outcome() == 'engaged'
    assert sim.tally.side_impacts == 3               # "at 0.32 s, a third side impact"
    rest = tr[i6].t - tr[i6 - 1].t
    assert 0.08 < rest < 0.12                        # rests on the face about 0.1 s
    assert 0.25 < tr[-1].t < 0.35


def test_case1_printed_law_is_the_papers_sequence(case):
    _, _, g = guards(case('case1', contact='printed'))
    assert g == [1, 6, 2, 7, 3, 7, 2, 10]


def test_case2_no_face_impact_engaged(case):
    sim, tr, g = guards(case('case2'))
    assert g[0] == 2 and (tr[0].src, tr[0].dst) == (L1, L3)
    assert 1 not in g and sim.tally.face_impacts == 0
    assert_side_impacts_alternate(tr)
    assert sim.tally.side_impacts >= 3
    assert g[-1] == 10 and tr[-1].dst == L4 and sim.outcome() == 'engaged'
    assert abs(sim.state.x - 0.015) < 1e-12


def test_case2_printed_law(case):
    _, _, g = guards(case('case2', contact='printed'))
    assert g[0] == 2 and g[-1] == 10 and 1 not in g


def test_case3_bounces_and_not_engaged(case):
    sim, tr, g = guards(case('case3'))
    assert g[0] == 2                                 # same start as case 2
    i1 = g.index(1)
    assert g.count(1) >= 3 and g.count(8) >= 3       # faces met again, bounces (g1/g8)
    assert 10 not in g and sim.outcome() == 'not_engaged'
    # the sleeve bounced off the front-end stop back past x0 before meeting the faces
    assert min(t.state.x for t in tr[:i1 + 1]) <= 0.0105


def test_blocked_when_face_friction_stops_the_mismatch(case):
    # 5 rpm cannot rotate the 31 deg of tooth face before friction sticks the two parts
    sim, tr, g = guards(case('case1', dw0_rpm=5.0, t_end=2.0))
    assert sim.outcome() == 'blocked' and sim.state.loc == L2 and sim.state.dw == 0.0
