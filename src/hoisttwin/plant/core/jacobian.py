"""The Jacobian of the equations, d(dx/dt)/dx, by central differences of the compiled laws.

One mechanism for every model and setting (lumped or N-link ropes, any controller, slip,
brake, buffers, events): each column is (f(x + h·e_i) − f(x − h·e_i)) / (2h), with the
absolute step h = :data:`FD_STEP`·s_i and s_i the state's scale (1 for positions in m,
angles in rad and speeds, 1e3 for the torque M in N·m). Absolute, not relative to |x_i|:
the equations depend on differences of positions (rope elongations of 0.1–10 mm between a
sheave, nodes and a car tens of metres apart), so a step scaled by |x_i| would slacken the
links it probes. The difference is taken between the two perturbed states as stored, so
that round-off in x ± h does not bias the slope. The
equations are linear in every state but q4 while the ropes are taut, so the differences are
exact there up to round-off (within 1e-6 of the equations differentiated by hand,
tests/test_analytic.py); across a switch of a one-sided law (a rope going slack, a limit)
they give the secant, which is what LSODA's Newton iteration needs. The derivatives of the
laws are thereby never written a second time.
"""

from __future__ import annotations

from typing import Any

from hoisttwin.plant.core.chain import chain_rhs
from hoisttwin.plant.core.lumped import lumped_rhs

__all__ = ["fd_jacobian", "FD_STEP", "LUMPED", "CHAIN"]

#: Perturbation of a state of scale 1: ε^(1/3) ≈ 6e-6 (ε = 2.2e-16), the central
#: difference's optimum between truncation (∝ h²) and round-off (∝ ε/h).
FD_STEP = 6e-6
#: Which equations: :func:`~hoisttwin.plant.core.lumped.lumped_rhs` or
#: :func:`~hoisttwin.plant.core.chain.chain_rhs`.
LUMPED, CHAIN = 0, 1


def fd_jacobian(kind: int, t: float, x: Any, P: Any, D: Any, n: int, starts: Any,
                speedc: Any, posc: Any, ripple: Any, chain_work: Any, scale: Any, work: Any,
                J: Any) -> None:
    """Write the Jacobian at (``t``, ``x``) into ``J`` (size × size); ``scale`` holds the
    states' typical scales, ``work`` is scratch of shape (3, size), ``chain_work`` that of
    :func:`chain_rhs` (any array for ``LUMPED``)."""
    size = x.shape[0]
    xp, f0, f1 = work[0], work[1], work[2]
    for k in range(size):
        xp[k] = x[k]
    for i in range(size):
        xi = x[i]
        h = FD_STEP * scale[i]
        hi = xi + h
        lo = xi - h
        xp[i] = hi
        if kind == LUMPED:
            lumped_rhs(t, xp, P, D, starts, speedc, posc, ripple, f1)
        else:
            chain_rhs(t, xp, P, D, n, starts, speedc, posc, ripple, chain_work, f1)
        xp[i] = lo
        if kind == LUMPED:
            lumped_rhs(t, xp, P, D, starts, speedc, posc, ripple, f0)
        else:
            chain_rhs(t, xp, P, D, n, starts, speedc, posc, ripple, chain_work, f0)
        xp[i] = xi
        inv = 1.0 / (hi - lo)
        for k in range(size):
            J[k, i] = (f1[k] - f0[k]) * inv
