"""Revolute Denavit–Hartenberg serial chains and the textbook Lagrange–Euler terms.

This is the *readable reference*: Fu, Gonzalez & Lee (1987) ch. 3, exactly as the thesis uses it
(Q, U_ij, U_ijk, pseudo-inertia J_i; D, h, c; per-link K_i and P_i). It is deliberately direct and
slow (O(n⁴) matrix products). :mod:`robi.arm.kernels` computes the same quantities fast; the tests
hold the two together and both against Pinocchio.

Conventions: standard DH, ⁱ⁻¹A_i = Rz(q_i + θ_i)·Tz(d_i)·Tx(a_i)·Rx(α_i), with each row of
``dh`` = (theta_offset, d, a, alpha) in (rad, m, m, rad). Because every joint angle enters as
+q_i + const, ∂(ⁱ⁻¹A_i)/∂q_i = Q·ⁱ⁻¹A_i and Fu's formulas hold verbatim. Link i's mass (kg),
centre of mass (m) and inertia about that centre (kg m²) are given in frame i; gravity (m/s²) in
base frame 0. Indices in code are 0-based (link 0 is the thesis' link 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["DHChain", "Q", "dh_transform", "pseudo_inertia"]

#: Fu's Q for a revolute joint: ∂Rz(q)/∂q = Q·Rz(q).
Q = np.array([[0.0, -1.0, 0, 0], [1.0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])


def dh_transform(q: float, theta_offset: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Return the 4×4 homogeneous transform Rz(q + θ)·Tz(d)·Tx(a)·Rx(α) (angles rad, lengths m).

    >>> np.allclose(dh_transform(0.0, 0.0, 1.0, 0.0, 0.0)[:3, 3], [0, 0, 1])
    True
    """
    ct, st = np.cos(q + theta_offset), np.sin(q + theta_offset)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def pseudo_inertia(mass: float, com: np.ndarray, inertia_com: np.ndarray) -> np.ndarray:
    """Fu's 4×4 pseudo-inertia J = ∫ r̃ r̃ᵀ dm (r̃ = [x, y, z, 1]) about the frame origin.

    Parameters
    ----------
    mass : float
        Mass (kg).
    com : array_like
        Centre of mass in the link frame (m).
    inertia_com : array_like
        Inertia tensor about the centre of mass in the link frame's axes (kg m²).
    """
    com = np.asarray(com, dtype=float)
    inertia_o = inertia_com + mass * (com @ com * np.eye(3) - np.outer(com, com))
    # ∫ r rᵀ dm = ½ tr(I)·E − I   (second moments from the inertia tensor)
    second = 0.5 * np.trace(inertia_o) * np.eye(3) - inertia_o
    J = np.zeros((4, 4))
    J[:3, :3] = second
    J[:3, 3] = J[3, :3] = mass * com
    J[3, 3] = mass
    return J


@dataclass(frozen=True)
class DHChain:
    """A fixed-base serial chain of n revolute joints in standard DH form.

    Attributes
    ----------
        dh: (n, 4) rows (theta_offset rad, d m, a m, alpha rad).
        link_mass: (n,) kg.
        link_com: (n, 3) centre of mass of link i in frame i (m).
        link_inertia: (n, 3, 3) inertia about the centre of mass, frame-i axes (kg m²).
        gravity: (3,) gravitational acceleration in base frame 0 (m/s²).
    """

    dh: np.ndarray
    link_mass: np.ndarray
    link_com: np.ndarray
    link_inertia: np.ndarray
    gravity: np.ndarray
    J: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Check the shapes (ValueError names the field) and precompute the pseudo-inertias."""
        for name, shape in (
            ("dh", (self.n, 4)),
            ("link_mass", (self.n,)),
            ("link_com", (self.n, 3)),
            ("link_inertia", (self.n, 3, 3)),
            ("gravity", (3,)),
        ):
            arr = np.ascontiguousarray(getattr(self, name), dtype=float)
            if arr.shape != shape:
                raise ValueError(f"{name} has shape {arr.shape}; allowed: {shape}")
            object.__setattr__(self, name, arr)
        J = np.array(
            [pseudo_inertia(m, c, i) for m, c, i in zip(
                self.link_mass, self.link_com, self.link_inertia, strict=True)]
        )
        object.__setattr__(self, "J", J)

    @property
    def n(self) -> int:
        """Number of joints (= links)."""
        return len(np.asarray(self.dh))

    # ----- kinematics --------------------------------------------------------------------
    def local_transforms(self, q: np.ndarray) -> list[np.ndarray]:
        """[⁰A_1, ¹A_2, …, ⁿ⁻¹A_n] at joint angles q (rad)."""
        return [dh_transform(q[i], *self.dh[i]) for i in range(self.n)]

    def transforms(self, q: np.ndarray) -> list[np.ndarray]:
        """[⁰A_0 = I, ⁰A_1, …, ⁰A_n]: frame i in the base frame."""
        out = [np.eye(4)]
        for A in self.local_transforms(q):
            out.append(out[-1] @ A)
        return out

    def _between(self, local: list[np.ndarray], j: int, i: int) -> np.ndarray:
        """ʲA_i for 0 ≤ j ≤ i ≤ n (frames numbered as in Fu: 0 is the base)."""
        T = np.eye(4)
        for k in range(j, i):
            T = T @ local[k]
        return T

    def U(self, q: np.ndarray) -> np.ndarray:
        """U[i, j] = ∂⁰A_i/∂q_j (links i = 1..n, joints j = 1..n, 0-based), shape (n, n, 4, 4)."""
        n, local = self.n, self.local_transforms(q)
        out = np.zeros((n, n, 4, 4))
        for i in range(n):
            for j in range(i + 1):
                out[i, j] = self._between(local, 0, j) @ Q @ self._between(local, j, i + 1)
        return out

    def U2(self, q: np.ndarray) -> np.ndarray:
        """U[i, j, k] = ∂²⁰A_i/∂q_j∂q_k, shape (n, n, n, 4, 4) (Fu eq. 3.2-20)."""
        n, local = self.n, self.local_transforms(q)
        out = np.zeros((n, n, n, 4, 4))
        for i in range(n):
            for j in range(i + 1):
                for k in range(i + 1):
                    lo, hi = min(j, k), max(j, k)
                    out[i, j, k] = (
                        self._between(local, 0, lo) @ Q @ self._between(local, lo, hi) @ Q
                        @ self._between(local, hi, i + 1)
                    )
        return out

    def U3(self, q: np.ndarray) -> np.ndarray:
        """U[i, j, k, l] = ∂³⁰A_i/∂q_j∂q_k∂q_l, shape (n, n, n, n, 4, 4).

        For revolute joints each derivative inserts Q before its joint's transform (twice, Q², for
        a repeated joint), the pattern of Fu's U_ijk carried one order further.
        """
        n, local = self.n, self.local_transforms(q)
        out = np.zeros((n, n, n, n, 4, 4))
        for i in range(n):
            for j in range(i + 1):
                for k in range(i + 1):
                    for m in range(i + 1):
                        a, b, c = sorted((j, k, m))
                        out[i, j, k, m] = (
                            self._between(local, 0, a) @ Q @ self._between(local, a, b) @ Q
                            @ self._between(local, b, c) @ Q @ self._between(local, c, i + 1)
                        )
        return out

    def linearisation(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Return the exact Jacobian ∂(q̇, q̈)/∂(q, q̇) (2n × 2n) of the L-E equations at a state.

        From U, U2 and U3 (no differencing):

        ∂q̈/∂q_l = −D⁻¹(∂D/∂q_l q̈ + ∂h/∂q_l + ∂c/∂q_l),   ∂q̈/∂q̇ = −D⁻¹ ∂h/∂q̇.
        """
        n = self.n
        U, U2, U3 = self.U(q), self.U2(q), self.U3(q)
        J, g = self.J, np.append(self.gravity, 0.0)
        D = self.mass_matrix(q)
        qdd = np.linalg.solve(D, np.asarray(tau, float) - self.bias(q, qd)
                              - self.gravity_torque(q))
        dD = np.zeros((n, n, n))  # dD[l, i, k]
        dh = np.zeros((n, n))  # dh[i, l] = ∂h_i/∂q_l
        dc = np.zeros((n, n))
        for i in range(n):
            for j in range(i, n):
                r = np.append(self.link_com[j], 1.0)
                for m in range(n):
                    dc[i, m] -= self.link_mass[j] * g @ U2[j, i, m] @ r
        for j in range(n):
            for i in range(n):
                for k in range(n):
                    for m in range(n):
                        dD[m, i, k] += np.trace(U2[j, k, m] @ J[j] @ U[j, i].T) + np.trace(
                            U[j, k] @ J[j] @ U2[j, i, m].T)
            V2 = np.einsum("kmab,k,m->ab", U2[j], qd, qd)  # Σ U_jkm q̇_k q̇_m
            for i in range(n):
                for m in range(n):
                    V3 = np.einsum("kpab,k,p->ab", U3[j, :, :, m], qd, qd)
                    dh[i, m] += np.trace(V3 @ J[j] @ U[j, i].T) + np.trace(
                        V2 @ J[j] @ U2[j, i, m].T)
        hc = self.coriolis_coefficients(q)
        dh_dqd = np.einsum("ikm,k->im", hc + hc.transpose(0, 2, 1), qd)
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -np.linalg.solve(D, np.einsum("lik,k->il", dD, qdd) + dh + dc)
        A[n:, n:] = -np.linalg.solve(D, dh_dqd)
        return A

    # ----- Lagrange–Euler terms ----------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """D(q) (n×n): D_ik = Σ_{j ≥ max(i,k)} Tr(U_jk J_j U_jiᵀ) (kg m²)."""
        U, n = self.U(q), self.n
        D = np.zeros((n, n))
        for i in range(n):
            for k in range(n):
                D[i, k] = sum(
                    np.trace(U[j, k] @ self.J[j] @ U[j, i].T) for j in range(max(i, k), n)
                )
        return D

    def coriolis_coefficients(self, q: np.ndarray) -> np.ndarray:
        """h_ikm = Σ_{j ≥ max(i,k,m)} Tr(U_jkm J_j U_jiᵀ), shape (n, n, n) (kg m²)."""
        U, U2, n = self.U(q), self.U2(q), self.n
        h = np.zeros((n, n, n))
        for i in range(n):
            for k in range(n):
                for m in range(n):
                    h[i, k, m] = sum(
                        np.trace(U2[j, k, m] @ self.J[j] @ U[j, i].T)
                        for j in range(max(i, k, m), n)
                    )
        return h

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis and centrifugal torques h_i = Σ_km h_ikm q̇_k q̇_m (N m)."""
        return np.einsum("ikm,k,m->i", self.coriolis_coefficients(q), qd, qd)

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Gravity torques c_i = Σ_{j ≥ i} −m_j g U_ji r̄_j (N m)."""
        U, n = self.U(q), self.n
        g = np.append(self.gravity, 0.0)
        c = np.zeros(n)
        for i in range(n):
            for j in range(i, n):
                c[i] -= self.link_mass[j] * g @ U[j, i] @ np.append(self.link_com[j], 1.0)
        return c

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = D⁻¹(τ − h − c) (rad/s²)."""
        rhs = np.asarray(tau, float) - self.bias(q, qd) - self.gravity_torque(q)
        return np.linalg.solve(self.mass_matrix(q), rhs)

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """τ = D q̈ + h + c (N m)."""
        return self.mass_matrix(q) @ qdd + self.bias(q, qd) + self.gravity_torque(q)

    def link_energies(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Give the per-link kinetic and potential energies (J), each shape (n,).

        K_i = ½ Σ_pr Tr(U_ip J_i U_irᵀ) q̇_p q̇_r and P_i = −m_i g·(⁰A_i r̄_i).
        """
        U, T, n = self.U(q), self.transforms(q), self.n
        g = np.append(self.gravity, 0.0)
        K, P = np.zeros(n), np.zeros(n)
        for i in range(n):
            V = np.einsum("pab,p->ab", U[i, : i + 1], qd[: i + 1])  # d⁰A_i/dt
            K[i] = 0.5 * np.trace(V @ self.J[i] @ V.T)
            P[i] = -self.link_mass[i] * g @ T[i + 1] @ np.append(self.link_com[i], 1.0)
        return K, P
