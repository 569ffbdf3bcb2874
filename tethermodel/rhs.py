"""The right-hand side of every model, written once (docs/model.md Sec. 2, docs/drag.md Sec. 4).

Leaf functions of scalars or arrays, with numpy ufuncs only: :mod:`tethermodel.eom` calls
them on arrays (and complex numbers, for the complex-step linearisation of
:mod:`tethermodel.linear`) for the scipy reference, and :mod:`tethermodel.engine` compiles
the same functions with numba for its kernels. No function here calls another (numba
compiles each on its own); the callers take the sines and cosines of the angles (libm in
numpy, polynomials in the engine) and compose the pieces per model.

Notation: state ``alpha1, alpha2, alpha1', alpha2'`` [rad, rad, -, -] with ``()' = d/dtheta``;
``s_j, c_j`` the sine and cosine of ``alpha_j``; ``st, ct`` of the true anomaly theta;
``k = 1 + e cos(theta)``, ``ik = 1 / k``, ``iL = 1 / eps_L``, ``ieL = 1 / (eps_m eps_L)`` (the
reciprocals come from the caller: the engine's loops vectorise only with few divisions);
forces in units of m1 L1^2 mu / r^3 (gravity) and generalised drag forces
``q_j = (r^3 / mu) Q_j / (m1 L1^2)`` [-].
"""

from __future__ import annotations

import numpy as np


def gravity_note(eps, s1, c1):
    """(G1, G2) of the Note's gravity, Eq. (3), last term of the left side [-]."""
    return 3 * (1 + eps) * s1 * c1, 0.0


def tidal_terms(eps, eL, s1, c1, s2, c2):
    """(G1 - G1 of the Note, G2) of second-order tidal gravity, model.md Sec. 2 [-]: the
    tidal model's gravity is :func:`gravity_note`'s G1 plus these terms."""
    return (eps * eL * (2 * s1 * c2 + c1 * s2),
            eps * eL * (2 * c1 * s2 + s1 * c2) + 3 * eps * eL * eL * s2 * c2)


def gravity_exact(eps, eL, lam, k, s1, c1, s2, c2):
    """(G1, G2) of inverse-square gravity, model.md Sec. 2 [-]; ``lam`` = L1/p, so
    ``lam k`` = L1/r (the expm1/log1p form has no cancellation for small L1/r)."""
    sd = s1 * c2 - c1 * s2
    cd = c1 * c2 + s1 * s2
    l = lam * k
    lg1 = -1.5 * np.log1p(-2 * l * c1 + l * l)  # model.md Sec. 2, f1 = (r/R1)^3
    lg2 = -1.5 * np.log1p(-2 * l * (c1 + eL * c2) + l * l * (1 + eL * eL + 2 * eL * cd))
    g1, g2, f2 = np.expm1(lg1) / l, np.expm1(lg2) / l, np.exp(lg2)
    return g1 * s1 + eps * g2 * s1 - eps * eL * f2 * sd, eps * eL * (g2 * s2 + f2 * sd)


def angle_difference(s1, c1, s2, c2):
    """(sin, cos) of alpha1 - alpha2."""
    return s1 * c2 - c1 * s2, c1 * c2 + s1 * s2


def second_derivatives(eps, eL, k, es, iL, ieL, ik, d1, d2, sd, cd, G1, G2, q1, q2):
    """(alpha1'', alpha2'') of the nonlinear models from their gravity (G1, G2) and the
    generalised drag forces (q1, q2), model.md Sec. 2:
    (1+eps) X1 + eps eL cd X2 = R1, cd X1 + eL X2 = R2, X_j = k alpha_j'' - 2 e st (alpha_j' + 1).
    ``sd, cd`` are the sine and cosine of alpha1 - alpha2 (:func:`angle_difference`) and
    ``es`` = 2 e sin(theta). One division by the determinant (the divider bounds the
    engine's vectorised loops)."""
    R1 = -eps * eL * k * (d2 + 1) * (d2 + 1) * sd - G1 + q1
    R2 = k * (d1 + 1) * (d1 + 1) * sd - (G2 - q2) * ieL
    idet = 1 / (1 + eps * sd * sd)  # the mass matrix's determinant over eps_L
    X1 = (R1 - eps * cd * R2) * idet
    X2 = ((1 + eps) * R2 - cd * R1) * idet * iL
    return (X1 + es * (d1 + 1)) * ik, (X2 + es * (d2 + 1)) * ik


def note_linear(eps, eL, e, iL, ieL, st, ct, ik, a1, a2, d1, d2, q1, q2):
    """(alpha1'', alpha2'') of Eq. (5) as printed, rows 1 and 2, with the generalised forces
    of the linearised right sides of Eqs. (3), (4)."""
    ec = e * ct
    k = 1 + ec
    es = 2 * e * st
    r1 = (es * d1 - (3 + eps * (4 + ec + eL)) * a1 + eps * (1 + eL) * k * a2 + es
          + q1 - q2 * iL)  # Eq. (5), row 1
    r2 = (es * eL * d2 + ((1 + eps) * (4 + ec) + eps * eL) * a1
          - (1 + eps + eps * eL) * k * a2 + eL * es - q1 + (1 + eps) * ieL * q2)  # row 2
    return r1 * ik, r2 * iL * ik


def drag_q(eL, ik, c1, c2, cd, bt, bp, a23, f1, f2, p21, p12, p22):
    """Generalised drag forces (q1, q2), drag.md Sec. 4, from the densities at the probes
    over the reference density (f1, f2), the tether's phi integrals (``p21`` = phi2 of link
    1, ``p12``, ``p22`` = phi1, phi2 of link 2, drag.md Sec. 3) and the mission's drag
    coefficients (bt tether, bp probes, a23 the probes' area ratio); ``cd`` is the cosine
    of alpha1 - alpha2."""
    I1 = f1 * p21  # drag.md Sec. 3: int_0^L1 rho s ds / (rho_ref L1^2)
    J2 = f2 * eL * p12  # int over link 2 of rho ds / (rho_ref L1)
    I2 = f2 * eL * eL * p22  # int over link 2 of rho u du / (rho_ref L1^2)
    n1, n2 = c1 * abs(c1), c2 * abs(c2)  # |v_n| v_n / V^2
    q1 = (bt * (n1 * I1 + n2 * cd * J2) + bp * c1 * (f1 + a23 * f2)) * ik  # drag.md Sec. 4
    q2 = (bt * n2 * I2 + bp * a23 * f2 * eL * c2) * ik  # drag.md Sec. 4, q2
    return q1, q2


def tension_gravity_tidal(eL, k, c1, c2, cd):
    """(g1, g2): the tidal field's pull along each link per unit of its length, in the
    tensions' units (model.md Sec. 4) [-]."""
    return k**3 * (1 - 3 * c1**2), k**3 * (cd + eL - 3 * (c1 + eL * c2) * c2)


def tension_gravity_exact(eL, lam, k, s1, c1, s2, c2):
    """(g1, g2) of inverse-square gravity: (g(R_j) - g(r)) . u_j / L1 in units of mu/p^3
    in the orbital frame (model.md Sec. 4) [-]; ``lam`` = L1/p."""
    r = 1 / k
    x1, z1 = r - lam * c1, -lam * s1
    x2, z2 = x1 - lam * eL * c2, z1 - lam * eL * s2
    n1 = (x1**2 + z1**2) ** 1.5
    n2 = (x2**2 + z2**2) ** 1.5
    return ((-(x1 / n1 - 1 / r**2) * c1 - z1 / n1 * s1) / lam,
            (-(x2 / n2 - 1 / r**2) * c2 - z2 / n2 * s2) / lam)


def tensions(eps, eL, k, es, d1, d2, sd, cd, dd1, g1, g2, F1, F2, s1, s2):
    """(T1, T2) of the upper and lower links in units of m1 L1 mu / p^3 (model.md Sec. 4)
    from alpha1'' (``dd1``), the field's pull along each link (g1, g2) and the probes'
    drag forces (F1, F2); ``es`` = 2 e sin(theta)."""
    X1 = k * dd1 - es * (d1 + 1)  # k^3 X1 = phi1 double dot [mu/p^3]
    T2 = eps * (k**3 * X1 * sd + k**4 * (1 + d1) ** 2 * cd + eL * k**4 * (1 + d2) ** 2 - g2) \
        + F2 * s2  # model.md Sec. 4, lower segment
    T1 = k**4 * (1 + d1) ** 2 - g1 + T2 * cd + F1 * s1  # model.md Sec. 4, upper segment
    return T1, T2
