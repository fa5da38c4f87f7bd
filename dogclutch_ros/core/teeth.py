"""
Tooth geometry beyond the paper's flat teeth: flanks with a back-taper (docs/model.md, 10).

A back-tapered flank is inclined by ``beta = back_taper`` [rad] to the axis, so that the
gap between two gear teeth widens with depth in the direction the transmitted torque turns
the sleeve tooth.  Engaged (l4), the sleeve tooth rides the loaded flank: in the plane
``q = (x_s, r xi)`` with mass matrix ``M = diag(m, J_red / r^2)`` the contact has the unit
normal ``n = (sin beta, -sg cos beta)`` and the surface direction ``t = (cos beta, sg sin
beta)``, ``sg = sign(a_rel)`` the loaded flank (``a_rel``: :class:`automaton.Inputs`).  The
lock keeps the normal gap ``n . q`` (the paper's Inv(l4) along the inclined flank), so the
sleeve slides along ``t`` only, ``xi' = sg tan(beta) x_s' / r``, with the contact force
``N (n - mu_flank sx t)`` (``sx`` the sliding direction).  From ``n . q'' = 0``::

    N = (sg cos(beta) r a_rel - sin(beta) F_act / m) / (n . M^-1 (n - mu_flank sx t))

constant while the inputs and ``sx`` are, so ``x_s`` and ``xi`` are parabolas: the closed
form stays exact.  At rest the torque pulls the sleeve in with ``T / r tan(beta)``
(``T = J_red abs(a_rel)``, the torque the teeth pass) and a pull-out takes
``T / r tan(beta + atan(mu_flank))`` (:func:`pull_out`).  ``beta = 0`` is flank friction
alone (automaton.flank_normal); the automaton takes this module's path only for
``beta > 0``, so flat teeth step exactly as before.

In free flight and in side impacts the tapered flanks are :mod:`~dogclutch_ros.core.taper`'s.
"""
import math
from typing import NamedTuple

from .xp import SCALAR


class Lock(NamedTuple):
    """
    The engaged sleeve sliding along the loaded tapered flank.

    ``N`` [N] the normal force (signed: < 0 where a push holds the flank on by the lock),
    ``acc_x`` [m/s^2] the sleeve's ``x_s''``, ``acc_xi`` [rad/s^2] the relative ``xi''``.
    """

    N: object
    acc_x: object
    acc_xi: object


class Mobility(NamedTuple):
    """``n . M^-1 n`` [1/kg] and ``n . M^-1 t`` [1/kg] of the tapered flank (module doc)."""

    w0: float
    w1: float


def tapered(p):
    """Return whether the flanks are back-tapered, under the unilateral law (teeth slide)."""
    return p.back_taper > 0.0 and p.unilateral


def mobility(p):
    """Return the flank's :class:`Mobility`: 1 / effective mass along n, and n-t coupling."""
    c, s = math.cos(p.back_taper), math.sin(p.back_taper)
    im, iy = 1.0 / p.m, p.r * p.r / p.J_red
    return Mobility(s * s * im + c * c * iy, s * c * (im - iy))


def wedged(p):
    """
    Return whether the friction wedges the tapered flank: ``n . M^-1 (n -+ mu t) <= 0``.

    Then the normal force of a slide is unbounded (Painleve's paradox): no closed form,
    and no physical answer without tooth compliance; such parameters are refused at load.
    """
    mob = mobility(p)
    return mob.w0 - p.mu_flank * abs(mob.w1) <= 0.0


def lock(p, a_rel, F, sx, xp=SCALAR):
    """
    Return the :class:`Lock` of a slide in direction ``sx`` (+1 in, -1 out) [module doc].

    ``a_rel`` [rad/s^2] the free relative acceleration of the shaft torques, ``F`` [N] the
    actuator force.  With no torque (``a_rel = 0``) no flank is loaded: ``N = 0``.  A lock
    pulled off the flank (``N < 0``) has its friction reversed with it, ``mu abs(N)``.
    """
    w, mu = xp.where, p.mu_flank
    c, s = math.cos(p.back_taper), math.sin(p.back_taper)
    mob = mobility(p)
    sg = w(a_rel > 0.0, 1.0, w(a_rel < 0.0, -1.0, 0.0))
    b = sg * c * p.r * a_rel - s * F / p.m                # -n . M^-1 f_ext [m/s^2]
    N_on = b / (mob.w0 - mu * sx * mob.w1)
    N = w(sg == 0.0, 0.0, w(N_on >= 0.0, N_on, b / (mob.w0 + mu * sx * mob.w1)))
    acc_x = (F + N * s - mu * abs(N) * sx * c) / p.m
    return Lock(N, acc_x, sg * (s / c) * acc_x / p.r)


def rest_slip(p, a_rel, F, xp=SCALAR):
    """
    Return how a sleeve at rest on the tapered flank slips: -1 out, +1 in, 0 held.

    Coulomb: the sleeve slides where the slide's own acceleration points its way.
    """
    w = xp.where
    out = lock(p, a_rel, F, -1.0, xp).acc_x < 0.0
    into = lock(p, a_rel, F, 1.0, xp).acc_x > 0.0
    return w(out, -1, w(into, 1, 0))


def onto_flank(s, p, a_rel):
    """
    Return the engaged state ``s`` with its slide set onto the flank ``a_rel`` loads.

    A torque that changes sign (or starts) while the sleeve slides loads the other flank:
    the velocity ``(x_s', r xi')`` loses its normal part in the metric of M (a plastic
    impact onto the new flank: no energy gained), so ``xi' = sg tan(beta) x_s' / r`` holds
    again.  A slide already on the loaded flank, or no loaded flank, is left as it is.
    """
    sg = 1.0 if a_rel > 0.0 else (-1.0 if a_rel < 0.0 else 0.0)
    c, sn = math.cos(p.back_taper), math.sin(p.back_taper)
    nq = sn * s.v - sg * c * p.r * s.dw                   # n . q' [m/s]
    if sg == 0.0 or abs(nq) <= 1e-12 * (sn * abs(s.v) + c * p.r * abs(s.dw)):
        return s
    k = nq / mobility(p).w0                               # the impulse per unit mass
    return s._replace(v=s.v - sn * k / p.m, dw=s.dw + sg * c * p.r * k / p.J_red)


def flank_offset(p, x):
    """
    Return how far [rad] each tapered flank has receded into its tooth at ``x_s = x`` [m].

    The gap ``[0, Phi_b]`` of ``xi'+`` widens with depth on both sides, by ``tan(beta) (x_s
    - x0) / r``, also into the front stop's compression past ``x0 + h_t`` (the force on
    the flank stays continuous there; docs/model.md, decision 10).  0 for flat teeth, and
    above ``x0``.  The geometry :func:`automaton.penetration` measures.
    """
    if not tapered(p) or x <= p.x0:
        return 0.0
    return math.tan(p.back_taper) * (x - p.x0) / p.r


def pull_in(p, T):
    """Axial force [N] the torque T [N m] through the tapered teeth pulls the sleeve in with."""
    return abs(T) / p.r * math.tan(p.back_taper)


def pull_out(p, T):
    """Pull [N] that slides the sleeve out against T [N m]: T / r tan(beta + atan mu_flank)."""
    return abs(T) / p.r * math.tan(p.back_taper + math.atan(p.mu_flank))
