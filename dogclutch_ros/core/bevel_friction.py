"""
Coulomb friction on an inclined tooth surface: a chamfer's bevel (docs/model.md, decision 11).

The same law serves a back-tapered flank in free flight and side contacts (decision 10):
each function takes the surface as an :class:`Incline` (``inc``), the bevel's by default.

The bevel's geometry, its switching lines, guards and jumps are :mod:`~dogclutch_ros.core.bevel`;
this module holds how flank friction (``mu_flank``, the flank's coefficient: the bevel is
the same tooth) acts on it, in the metric of the mass matrix ``M = diag(m, J_red / r^2)`` in
the plane ``q = (x_s, r xi)``, given its normal force ``N`` (bevel.normal_force).  The
bevel's inward unit normal is ``n = (cos alpha, side sin alpha)`` and its surface ``t =
(side sin alpha, -cos alpha)``; sliding, the force is ``N (n + mu_flank sx t)`` with ``sx =
sign(t . q')`` the slip: the frictionless form with another direction and ``mob = n.M^-1 (n
+ mu_flank sx t)`` (:func:`direction`; ``mob <= 0`` is a wedge, refused at load,
:func:`wedged`).  At zero slip rate it slides back or sticks (:func:`rest_slip`, Coulomb).
Stuck, the sleeve moves along n alone on the effective mass ``n . M n`` until the
tangential reaction reaches ``mu_flank N``.  The pressed bevel's depth is a damped
oscillator whose ``w`` and ``zeta`` depend on how it moves (:func:`mode`,
:func:`oscillators`).
"""
import math
from typing import NamedTuple


class Incline(NamedTuple):
    """
    An inclined tooth surface in ``q = (x_s, r xi)``: a bevel, or a back-tapered flank.

    Its inward unit normal is ``n = (cs, side sn)`` [-], its spring-damper ``k`` [N/m],
    ``d`` [N s/m] acts on the depth along n, and its level passes through the corner
    ``(x_c, r edge)`` [m] (bevel.level).  The bevel's is :func:`incline`, the tapered
    flank's teeth.incline.
    """

    cs: float
    sn: float
    k: float
    d: float
    x_c: float


def incline(p):
    """Return the bevel's :class:`Incline`: alpha from the face plane, the face's k and d."""
    return Incline(math.cos(p.chamfer), math.sin(p.chamfer), p.k, p.d,
                   p.x0 + p.chamfer_depth)


def _cs(p, inc):
    """Return ``(cos, sin)`` of the surface ``inc`` (None: the bevel's alpha)."""
    return (math.cos(p.chamfer), math.sin(p.chamfer)) if inc is None else (inc.cs, inc.sn)


def mobility(p, inc=None):
    """Return ``n . M^-1 n`` [1/kg] of a bevel (either side)."""
    c, s = _cs(p, inc)
    return c * c / p.m + s * s * p.r * p.r / p.J_red


def coupling(p, inc=None):
    """Return ``side n . M^-1 t`` [1/kg]: how the bevel's normal and tangent couple in M."""
    c, s = _cs(p, inc)
    return s * c * (1.0 / p.m - p.r * p.r / p.J_red)


def _tmt(p, inc=None):
    """Return ``t . M^-1 t`` [1/kg] (either side)."""
    c, s = _cs(p, inc)
    return s * s / p.m + c * c * p.r * p.r / p.J_red


def direction(p, side, slip, inc=None):
    """
    Return ``(vx, vy, mob)`` of the sliding bevel's force ``N (n + mu_flank slip t)``.

    ``(vx, vy)`` [-] is its direction in ``(x_s, r xi)``, ``mob = n . M^-1 (n + mu_flank
    slip t)`` [1/kg] (module doc).  With ``mu_flank = 0`` it is the normal and ``n . M^-1
    n``, bit for bit.
    """
    (c, s), f = _cs(p, inc), p.mu_flank * slip
    return c + f * side * s, side * s - f * c, mobility(p, inc) + f * side * coupling(p, inc)


def wedged(p):
    """
    Return whether the friction wedges the bevel: ``n . M^-1 (n -+ mu_flank t) <= 0``.

    Then the depth of a slide would grow without bound against any spring (as
    teeth.wedged): such parameters are refused at load.
    """
    return mobility(p) - p.mu_flank * abs(coupling(p)) <= 0.0


def _stuck_mass(p, inc=None):
    """Return ``n . M n`` [kg]: the effective mass of the stuck bevel (it moves along n)."""
    c, s = _cs(p, inc)
    return c * c * p.m + s * s * p.J_red / (p.r * p.r)


def mode(s, p):
    """
    Return how an l5 state's bevel moves: 0 stuck, else ``side sx`` (+-1; frictionless +1).

    ``n . M^-1 (n + mu_flank sx t)`` depends on the slip direction ``sx`` only through
    ``side sx`` (:func:`direction`), and so does the pressed bevel's oscillator.
    """
    if p.mu_flank == 0.0 or not s.ax_on:
        return 1
    return s.side * s.sx


def oscillators(p, inc=None):
    """
    ``{mode: (w, zeta)}`` [rad/s, -] of the pressed bevel's depth, by :func:`mode`.

    Sliding, ``d_b'' + mob (d d_b' + k d_b) = b`` (:func:`direction`); stuck, the spring on
    the effective mass ``n . M n``.
    """
    k, d = (p.k, p.d) if inc is None else (inc.k, inc.d)
    out = {}
    for slip in (1, -1):                        # side +1: mode = slip
        mob = direction(p, 1, slip, inc)[2]
        w = math.sqrt(mob * k)
        out[slip] = (w, mob * d / (2.0 * w))
    mn = _stuck_mass(p, inc)
    out[0] = (math.sqrt(k / mn), d / (2.0 * math.sqrt(k * mn)))
    return out


def tangent(p, side, inc=None):
    """Coefficients ``(tx, txi)`` [-, m] of the slip rate t . q' (t = (side sin, -cos) alpha)."""
    c, s = _cs(p, inc)
    return side * s, -c * p.r


def tangential(s, p, u, inc=None):
    """
    ``(a0, cn, ct)`` [m/s^2, 1/kg, 1/kg]: ``t.M^-1 f``, ``t.M^-1 n``, ``t.M^-1 t`` of side s.side.

    Sliding in ``sx`` the slip accelerates at ``t . q'' = a0 - N (cn + mu_flank sx ct)``.
    """
    tx, txi = tangent(p, s.side, inc)
    return tx * u.F / p.m + txi * u.a_rel, s.side * coupling(p, inc), _tmt(p, inc)


def rest_slip(s, p, u, N, inc=None):
    """
    Return how the pressed bevel at zero slip rate slips: +1, -1, or 0 (stuck, Coulomb).

    ``N`` [N] is its normal force (bevel.normal_force; a pull counts as none).  It slides
    where the slide's own tangential acceleration points its way; with ``|a0 - N cn| <=
    mu_flank N ct`` neither does, and the friction holds it.
    """
    N = max(N, 0.0)
    a0, cn, ct = tangential(s, p, u, inc)
    if a0 - N * (cn + p.mu_flank * ct) > 0.0:
        return 1
    return -1 if a0 - N * (cn - p.mu_flank * ct) < 0.0 else 0


def stick(s, p, inc=None):
    """
    Return s stuck on its bevel: ``sx = 0``, ``t . q' = 0`` by the impulse along t.

    ``M dq' = lam t`` with ``lam = -t.q' / t.M^-1 t`` (a plastic impact in the metric of M:
    it takes ``(t.q')^2 / (2 t.M^-1 t)`` of energy, never gives any).
    """
    tx, txi = tangent(p, s.side, inc)
    lam = -(tx * s.v + txi * s.dw) / _tmt(p, inc)
    return s._replace(v=s.v + lam * tx / p.m, dw=s.dw + lam * txi / p.J_red, sx=0)


def load(s, p, u, stuck=None, inc=None):
    """
    Return ``(fx0, fx1, tq0, tq1)``: the pressed bevel's load, affine in N.

    The axial force ``fx0 + fx1 N`` [N] pushing the sleeve back, the torque ``tq0 + tq1 N``
    [N m] on the relative.

    Sliding, ``N (n + mu_flank sx t)``; stuck, ``N n + T t`` with the tangential reaction
    ``T = (a0 - N cn) / ct`` that keeps ``t . q'' = 0`` (:func:`tangential`).  ``stuck``
    defaults to the bevel's :func:`mode`.
    """
    if mode(s, p) == 0 if stuck is None else stuck:
        a0, cn, ct = tangential(s, p, u, inc)
        c, sn = _cs(p, inc)
        sn = s.side * sn
        return (sn * a0 / ct, c - sn * cn / ct, -c * p.r * a0 / ct,
                (sn + c * cn / ct) * p.r)
    vx, vy, _ = direction(p, s.side, s.sx if p.mu_flank > 0.0 else 0, inc)
    return 0.0, vx, 0.0, vy * p.r
