"""
Coulomb friction on the chamfered tips' bevel (docs/model.md, decision 11).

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


def mobility(p):
    """Return ``n . M^-1 n`` [1/kg] of a bevel (either side)."""
    c, s = math.cos(p.chamfer), math.sin(p.chamfer)
    return c * c / p.m + s * s * p.r * p.r / p.J_red


def coupling(p):
    """Return ``side n . M^-1 t`` [1/kg]: how the bevel's normal and tangent couple in M."""
    c, s = math.cos(p.chamfer), math.sin(p.chamfer)
    return s * c * (1.0 / p.m - p.r * p.r / p.J_red)


def _tmt(p):
    """Return ``t . M^-1 t`` [1/kg] (either side)."""
    c, s = math.cos(p.chamfer), math.sin(p.chamfer)
    return s * s / p.m + c * c * p.r * p.r / p.J_red


def direction(p, side, slip):
    """
    Return ``(vx, vy, mob)`` of the sliding bevel's force ``N (n + mu_flank slip t)``.

    ``(vx, vy)`` [-] is its direction in ``(x_s, r xi)``, ``mob = n . M^-1 (n + mu_flank
    slip t)`` [1/kg] (module doc).  With ``mu_flank = 0`` it is the normal and ``n . M^-1
    n``, bit for bit.
    """
    c, s, f = math.cos(p.chamfer), math.sin(p.chamfer), p.mu_flank * slip
    return c + f * side * s, side * s - f * c, mobility(p) + f * side * coupling(p)


def wedged(p):
    """
    Return whether the friction wedges the bevel: ``n . M^-1 (n -+ mu_flank t) <= 0``.

    Then the depth of a slide would grow without bound against any spring (as
    teeth.wedged): such parameters are refused at load.
    """
    return mobility(p) - p.mu_flank * abs(coupling(p)) <= 0.0


def _stuck_mass(p):
    """Return ``n . M n`` [kg]: the effective mass of the stuck bevel (it moves along n)."""
    c, s = math.cos(p.chamfer), math.sin(p.chamfer)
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


def oscillators(p):
    """
    ``{mode: (w, zeta)}`` [rad/s, -] of the pressed bevel's depth, by :func:`mode`.

    Sliding, ``d_b'' + mob (d d_b' + k d_b) = b`` (:func:`direction`); stuck, the spring on
    the effective mass ``n . M n``.
    """
    out = {}
    for slip in (1, -1):                        # side +1: mode = slip
        mob = direction(p, 1, slip)[2]
        w = math.sqrt(mob * p.k)
        out[slip] = (w, mob * p.d / (2.0 * w))
    mn = _stuck_mass(p)
    out[0] = (math.sqrt(p.k / mn), p.d / (2.0 * math.sqrt(p.k * mn)))
    return out


def tangent(p, side):
    """Coefficients ``(tx, txi)`` [-, m] of the slip rate t . q' (t = (side sin, -cos) alpha)."""
    return side * math.sin(p.chamfer), -math.cos(p.chamfer) * p.r


def tangential(s, p, u):
    """
    ``(a0, cn, ct)`` [m/s^2, 1/kg, 1/kg]: ``t.M^-1 f``, ``t.M^-1 n``, ``t.M^-1 t`` of side s.side.

    Sliding in ``sx`` the slip accelerates at ``t . q'' = a0 - N (cn + mu_flank sx ct)``.
    """
    tx, txi = tangent(p, s.side)
    return tx * u.F / p.m + txi * u.a_rel, s.side * coupling(p), _tmt(p)


def rest_slip(s, p, u, N):
    """
    Return how the pressed bevel at zero slip rate slips: +1, -1, or 0 (stuck, Coulomb).

    ``N`` [N] is its normal force (bevel.normal_force; a pull counts as none).  It slides
    where the slide's own tangential acceleration points its way; with ``|a0 - N cn| <=
    mu_flank N ct`` neither does, and the friction holds it.
    """
    N = max(N, 0.0)
    a0, cn, ct = tangential(s, p, u)
    if a0 - N * (cn + p.mu_flank * ct) > 0.0:
        return 1
    return -1 if a0 - N * (cn - p.mu_flank * ct) < 0.0 else 0


def stick(s, p):
    """
    Return s stuck on its bevel: ``sx = 0``, ``t . q' = 0`` by the impulse along t.

    ``M dq' = lam t`` with ``lam = -t.q' / t.M^-1 t`` (a plastic impact in the metric of M:
    it takes ``(t.q')^2 / (2 t.M^-1 t)`` of energy, never gives any).
    """
    tx, txi = tangent(p, s.side)
    lam = -(tx * s.v + txi * s.dw) / _tmt(p)
    return s._replace(v=s.v + lam * tx / p.m, dw=s.dw + lam * txi / p.J_red, sx=0)


def load(s, p, u):
    """
    Return ``(fx0, fx1, tq0, tq1)``: the pressed bevel's load, affine in N.

    The axial force ``fx0 + fx1 N`` [N] pushing the sleeve back, the torque ``tq0 + tq1 N``
    [N m] on the relative.

    Sliding, ``N (n + mu_flank sx t)``; stuck, ``N n + T t`` with the tangential reaction
    ``T = (a0 - N cn) / ct`` that keeps ``t . q'' = 0`` (:func:`tangential`).
    """
    if mode(s, p) == 0:
        a0, cn, ct = tangential(s, p, u)
        c, sn = math.cos(p.chamfer), s.side * math.sin(p.chamfer)
        return (sn * a0 / ct, c - sn * cn / ct, -c * p.r * a0 / ct,
                (sn + c * cn / ct) * p.r)
    vx, vy, _ = direction(p, s.side, s.sx if p.mu_flank > 0.0 else 0)
    return 0.0, vx, 0.0, vy * p.r
