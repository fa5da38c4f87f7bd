"""An independent reference: the same equations by scipy solve_ivp (Radau, events)."""
import math

from dogclutch_ros.core import Simulator, sleeve_gear
import numpy as np
import pytest
from scipy.integrate import solve_ivp


def _phase(rhs, t0, y0, event, direction, t_max=0.2):
    event.terminal, event.direction = True, direction
    sol = solve_ivp(rhs, (t0, t0 + t_max), y0, method='Radau', events=event,
                    rtol=1e-12, atol=1e-14, first_step=1e-9, max_step=2e-5)
    assert sol.t_events[0].size, 'reference event not reached'
    return sol.t_events[0][0], sol.y_events[0][0]


def _y0(p):
    # y = x, v, theta_s, omega_s, theta_g, omega_g
    return np.array([p.x_s_i, p.v_s0, 0.0, p.omega_s0, p.xi0, p.omega_s0 + p.dw0])


def test_free_flight_into_one_face_impact(case):
    """l1 -> l2 (g1) at x0, face friction, unilateral release, back to l1 (g8)."""
    p = case('case1')
    F = p.F_act

    def free(t, y):
        return [y[1], F / p.m, y[3], 0.0, y[5], 0.0]

    def face(t, y):
        Fc = p.k * (y[0] - p.x0) + p.d * y[1]
        Tf = p.mu * p.r * Fc * math.copysign(1.0, y[5] - y[3])
        return [y[1], (F - Fc) / p.m, y[3], Tf / p.J_s, y[5], -Tf / p.J_g]

    t1, y1 = _phase(free, 0.0, _y0(p), lambda t, y: y[0] - p.x0, 1)
    t2, y2 = _phase(face, t1, y1, lambda t, y: p.k * (y[0] - p.x0) + p.d * y[1], -1)
    t3, y3 = _phase(free, t2, y2, lambda t, y: y[0] - p.x0, -1)

    sim = Simulator(p)
    tr = sim.advance(t3 + 1e-7, F)[:2]
    assert [t.guard for t in tr] == [1, 8]
    assert tr[0].t == pytest.approx(t1, abs=1e-9)
    assert tr[1].t == pytest.approx(t3, abs=1e-9)
    s = tr[1].state
    _, w_s, _, w_g = sleeve_gear(s, p)
    assert s.v == pytest.approx(y3[1], rel=1e-6)
    assert w_g - w_s == pytest.approx(y3[5] - y3[3], rel=1e-7)


def test_one_side_impact(case):
    """l1 -> l3 on the leading flank (g2), flank spring-damper, release, back to l1 (g7)."""
    p = case('case2')
    F = p.F_act
    t_arr = math.sqrt(2 * (p.x0 - p.x_s_i) * p.m / F)
    edge = math.floor((p.xi0 + p.dw0 * t_arr) / p.phi) * p.phi + p.Phi_b

    def free(t, y):
        return [y[1], F / p.m, y[3], 0.0, y[5], 0.0]

    def side(t, y):
        Tc = p.k_t * (y[4] - y[2] - edge) + p.d_t * (y[5] - y[3])
        return [y[1], F / p.m, y[3], Tc / p.J_s, y[5], -Tc / p.J_g]

    t1, y1 = _phase(free, 0.0, _y0(p), lambda t, y: y[4] - y[2] - edge, 1)
    t2, y2 = _phase(side, t1, y1, lambda t, y: p.k_t * (y[4] - y[2] - edge)
                    + p.d_t * (y[5] - y[3]), -1)
    t3, y3 = _phase(free, t2, y2, lambda t, y: y[4] - y[2] - edge, -1)

    sim = Simulator(p)
    tr = sim.advance(t3 + 1e-7, F)
    assert [t.guard for t in tr] == [2, 7]
    assert tr[0].t == pytest.approx(t1, abs=1e-9)
    assert tr[1].t == pytest.approx(t3, abs=1e-9)
    _, w_s, _, w_g = sleeve_gear(tr[1].state, p)
    assert w_g - w_s == pytest.approx(y3[5] - y3[3], rel=1e-7)
    assert w_s == pytest.approx(y3[3], rel=1e-7)
