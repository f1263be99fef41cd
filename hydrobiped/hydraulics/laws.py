"""Basic hydraulic laws shared by every component (docs/model.md, Circuit).

One orifice law and one relief law; components compose them.  Scalar,
numba-compiled, SI units.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["orifice_flow", "orifice_flow_k", "orifice_dflow", "relief_flow", "bulk_modulus_eff",
           "P_ATM"]

P_ATM = 101300.0  # Pa, entrained air (docs/model.md, Effect catalogue)


@njit(cache=True)
def orifice_flow(cda, dp, rho, dp_cr):
    """Smoothed laminar-turbulent orifice, m^3/s in the direction of dp:

    Q = CdA * sqrt(2/rho) * dp / (dp^2 + dp_cr^2)^(1/4)
    """
    return orifice_flow_k(cda, dp, math.sqrt(2.0 / rho), dp_cr * dp_cr)


@njit(cache=True, inline="always")
def orifice_flow_k(cda, dp, k_rho, dp_cr2):
    """:func:`orifice_flow` with its constants given, ``k_rho = sqrt(2/rho)``
    and ``dp_cr2 = dp_cr^2`` (the same arithmetic; a kernel that evaluates
    many orifices computes them once)."""
    return cda * k_rho * dp / math.sqrt(math.sqrt(dp * dp + dp_cr2))


@njit(cache=True)
def orifice_dflow(cda, dp, rho, dp_cr):
    """d(orifice_flow)/d(dp) (m^3/(s Pa)); maximum 1/sqrt(dp_cr) at dp = 0."""
    s = dp * dp + dp_cr * dp_cr
    return cda * math.sqrt(2.0 / rho) * (s - 0.5 * dp * dp) / (s * math.sqrt(math.sqrt(s)))


@njit(cache=True)
def relief_flow(p, p_set, g):
    """Relief valve to tank: Q = G * max(0, p - p_set)."""
    return g * (p - p_set) if p > p_set else 0.0


@njit(cache=True)
def bulk_modulus_eff(p, k_oil, x0):
    """Effective bulk modulus with entrained air (isothermal; docs/model.md, Effect catalogue).

    a = x0*p_atm/(p + p_atm); K_eff = ((1-x0) + a) / ((1-x0)/K + a/(p + p_atm)).
    Returns K for x0 = 0.
    """
    if x0 <= 0.0:
        return k_oil
    pabs = p + P_ATM
    a = x0 * P_ATM / pabs
    return ((1.0 - x0) + a) / ((1.0 - x0) / k_oil + a / pabs)
