"""Linear stability of ROBI about upright, straight running at a wheel rate ω0.

The state is y = (χ, ψ, θ, χ̇, ψ̇, θ̇) (rad, rad/s). :func:`linearise` gives the Jacobian of
y' = f(y) at y* = (0, 0, 0, 0, 0, ω0) analytically, from the Lagrange–Euler terms and their
derivatives (:meth:`robi.arm.chain.DHChain.linearisation`: U, U_ijk and third derivatives), or, as a
check, by fourth-order central differences of the compiled right-hand side; the two agree to
about 1e-11. θ is cyclic and θ̇ does not enter the lean/steer equations at first order, so the
lean/steer eigenvalues are those of the 4×4 block on (χ, ψ, χ̇, ψ̇) (spec §9): one real root
stays positive at every speed.

Upright is an equilibrium only for a laterally symmetric bicycle (Table 2's rear x̄ = −0.005 m
tips it); the linearisation is about upright regardless, as in spec §10.

With a leaning rider the state is (χ, ψ, θ, φ, rates) and the block is 6×6 on (χ, ψ, φ, their
rates): the hip hinge's spring and damper are in it.
"""

from __future__ import annotations

import numpy as np

from robi.arm.model import RobiModel

__all__ = ["growth_rate_and_frequency", "lean_steer_eigenvalues", "linearise"]

def _lean_steer(n: int) -> list[int]:
    """Return the indices of y = [q, q̇] without the cyclic wheel angle and its rate."""
    angles = [i for i in range(n) if i != 2]
    return angles + [n + i for i in angles]


def linearise(model: RobiModel, omega0: float, method: str = "analytic",
              step: float = 1e-4) -> np.ndarray:
    """Return the 2n×2n Jacobian ∂f/∂y at upright with θ̇ = ω0 (rad/s), zero torques.

    Units 1/s and 1/s²; n = 3, or 4 with a leaning rider. ``method`` "analytic" (default) or
    "numeric" (central differences with ``step``).
    """
    if method == "analytic":
        return model.jacobian(omega0)
    n = model.n
    y0 = np.zeros(2 * n)
    y0[n + 2] = float(omega0)
    tau = np.zeros(n)
    if method != "numeric":
        raise ValueError(f"method = {method!r}: allowed: analytic, numeric")

    def f(y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[n:], model.forward_dynamics(y[:n], y[n:], tau)])

    J = np.zeros((2 * n, 2 * n))
    for k in range(2 * n):
        e = np.zeros(2 * n)
        e[k] = step
        J[:, k] = (8 * (f(y0 + e) - f(y0 - e)) - (f(y0 + 2 * e) - f(y0 - 2 * e))) / (12 * step)
    return J


def lean_steer_eigenvalues(model: RobiModel, omega0: np.ndarray | float) -> np.ndarray:
    """Eigenvalues (1/s) of the lean/steer block (with a leaning rider's) at each ω0 (rad/s).

    Shape (m, 4), or (m, 6) with a leaning rider; sorted by real part.
    """
    speeds = np.atleast_1d(np.asarray(omega0, float))
    idx = _lean_steer(model.n)
    out = np.zeros((speeds.size, len(idx)), complex)
    for i, w in enumerate(speeds):
        ev = np.linalg.eigvals(linearise(model, w)[np.ix_(idx, idx)])
        out[i] = ev[np.lexsort((ev.imag, ev.real))]
    return out


def growth_rate_and_frequency(ev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row of eigenvalues.

    The largest real part b (1/s) and the largest |imaginary part| ω (rad/s), the quantities of the
    thesis' curve fit (spec §10).
    """
    ev = np.atleast_2d(ev)
    return ev.real.max(axis=1), np.abs(ev.imag).max(axis=1)
