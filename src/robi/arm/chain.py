"""Revolute Denavit–Hartenberg chains and trees, and the textbook Lagrange–Euler terms.

This is the *readable reference*: Fu, Gonzalez & Lee (1987) ch. 3, exactly as the thesis uses it
(Q, U_ij, U_ijk, pseudo-inertia J_i; D, h, c; per-link K_i and P_i). It is deliberately direct and
slow (O(n⁴) matrix products). :mod:`robi.arm.kernels` computes the same quantities fast; the tests
hold the two together and both against Pinocchio.

Conventions: standard DH, ⁱ⁻¹A_i = Rz(q_i + θ_i)·Tz(d_i)·Tx(a_i)·Rx(α_i), with each row of
``dh`` = (theta_offset, d, a, alpha) in (rad, m, m, rad). Because every joint angle enters as
+q_i + const, ∂(ⁱ⁻¹A_i)/∂q_i = Q·ⁱ⁻¹A_i and Fu's formulas hold verbatim. Link i's mass (kg),
centre of mass (m) and inertia about that centre (kg m²) are given in frame i; gravity (m/s²) in
base frame 0. Indices in code are 0-based (link 0 is the thesis' link 1).

A **tree** (a rider's upper body branching off the rear frame) has a parent array: joint i turns
link i relative to link ``parent[i]`` (−1: the base), with parents numbered before their children,
and an optional fixed placement X_i (4×4) of the joint in its parent's frame:
ᵖA_i = X_i·Rz(q_i + θ_i)·Tz(d_i)·Tx(a_i)·Rx(α_i). Fu's formulas carry over with the joint's
twist S_j = B_j Q B_j⁻¹ in the base frame (B_j = ⁰A_p X_j, the joint's own frame):
U_ij = S_j ⁰A_i when joint j is link i's ancestor (or its own joint), else 0, and U_ijk =
S_a S_b ⁰A_i with a the nearer the base. For a serial chain (the default) this is Fu's
U_ij = ⁰A_{j−1} Q ʲ⁻¹A_i exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["DHChain", "Q", "dh_transform", "pseudo_inertia", "rigid_inverse"]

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


def rigid_inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of a 4×4 rigid transform [R p; 0 1]: [Rᵀ −Rᵀp; 0 1].

    >>> T = dh_transform(0.3, 0.1, 0.2, 0.4, 0.5)
    >>> np.allclose(rigid_inverse(T) @ T, np.eye(4))
    True
    """
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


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
    """A fixed-base chain or tree of n revolute joints in standard DH form.

    Attributes
    ----------
    dh : (n, 4) array
        Rows (theta_offset rad, d m, a m, alpha rad).
    link_mass : (n,) array
        kg.
    link_com : (n, 3) array
        Centre of mass of link i in frame i (m).
    link_inertia : (n, 3, 3) array
        Inertia about the centre of mass, frame-i axes (kg m²).
    gravity : (3,) array
        Gravitational acceleration in base frame 0 (m/s²).
    parent : (n,) int array, optional
        Link i's parent link (−1: the base), each parent numbered before its children; default
        the serial chain (−1, 0, 1, …).
    placement : (n, 4, 4) array, optional
        Rigid transform (m) from the parent's frame to joint i's frame (its z axis is the joint
        axis) before the DH transform; default identity (joint i turns about the parent
        frame's z, as in a DH chain).
    """

    dh: np.ndarray
    link_mass: np.ndarray
    link_com: np.ndarray
    link_inertia: np.ndarray
    gravity: np.ndarray
    parent: np.ndarray | None = None
    placement: np.ndarray | None = None
    J: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Check shapes and the tree (ValueError names the field) and precompute J_i."""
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
        object.__setattr__(self, "parent", check_parent(self.parent, self.n))
        object.__setattr__(self, "placement", check_placement(self.placement, self.n))
        J = np.array(
            [pseudo_inertia(m, c, i) for m, c, i in zip(
                self.link_mass, self.link_com, self.link_inertia, strict=True)]
        )
        object.__setattr__(self, "J", J)

    @property
    def n(self) -> int:
        """Number of joints (= links)."""
        return len(np.asarray(self.dh))

    @property
    def is_serial(self) -> bool:
        """Whether this is a plain DH chain (serial parents, identity placements)."""
        return bool(np.array_equal(self.parent, np.arange(-1, self.n - 1))
                    and np.array_equal(self.placement, np.tile(np.eye(4), (self.n, 1, 1))))

    @property
    def supports(self) -> np.ndarray:
        """(n, n) bool: ``supports[i, j]`` when joint j moves link i (j is i or an ancestor)."""
        out = np.zeros((self.n, self.n), dtype=bool)
        for i in range(self.n):
            j = i
            while j >= 0:
                out[i, j] = True
                j = self.parent[j]
        return out

    # ----- kinematics --------------------------------------------------------------------
    def local_transforms(self, q: np.ndarray) -> list[np.ndarray]:
        """[ᵖA_1, …, ᵖA_n]: link i's frame in its parent's at joint angles q (rad)."""
        return [self.placement[i] @ dh_transform(q[i], *self.dh[i]) for i in range(self.n)]

    def transforms_at(self, q: np.ndarray) -> np.ndarray:
        """⁰A_0 … ⁰A_n for many samples at once: q (m, n) rad, out (m, n + 1, 4, 4).

        The same frames as :meth:`transforms`, computed for every sample together (a run's
        thousand frames for the 3D view in about a millisecond rather than 70 ms).
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        m = q.shape[0]
        out = np.zeros((m, self.n + 1, 4, 4))
        out[:, 0] = np.eye(4)
        for i in range(self.n):
            theta, d, a, alpha = self.dh[i]
            ct, st = np.cos(q[:, i] + theta), np.sin(q[:, i] + theta)
            ca, sa = np.cos(alpha), np.sin(alpha)
            A = np.zeros((m, 4, 4))
            A[:, 0, 0], A[:, 0, 1], A[:, 0, 2], A[:, 0, 3] = ct, -st * ca, st * sa, a * ct
            A[:, 1, 0], A[:, 1, 1], A[:, 1, 2], A[:, 1, 3] = st, ct * ca, -ct * sa, a * st
            A[:, 2, 1], A[:, 2, 2], A[:, 2, 3], A[:, 3, 3] = sa, ca, d, 1.0
            out[:, i + 1] = out[:, self.parent[i] + 1] @ self.placement[i] @ A
        return out

    def transforms(self, q: np.ndarray) -> list[np.ndarray]:
        """[⁰A_0 = I, ⁰A_1, …, ⁰A_n]: frame i in the base frame."""
        out = [np.eye(4)]
        for i, A in enumerate(self.local_transforms(q)):
            out.append(out[self.parent[i] + 1] @ A)
        return out

    def twists(self, q: np.ndarray) -> np.ndarray:
        """S_j = B_j Q B_j⁻¹ (n, 4, 4): ∂T/∂q_j = S_j T for every frame T that joint j moves."""
        T = self.transforms(q)
        out = np.zeros((self.n, 4, 4))
        for j in range(self.n):
            B = T[self.parent[j] + 1] @ self.placement[j]
            out[j] = B @ Q @ rigid_inverse(B)
        return out

    def U(self, q: np.ndarray) -> np.ndarray:
        """U[i, j] = ∂⁰A_i/∂q_j (links i = 1..n, joints j = 1..n, 0-based), shape (n, n, 4, 4)."""
        n, T, S, moves = self.n, self.transforms(q), self.twists(q), self.supports
        out = np.zeros((n, n, 4, 4))
        for i in range(n):
            for j in np.flatnonzero(moves[i]):
                out[i, j] = S[j] @ T[i + 1]
        return out

    def U2(self, q: np.ndarray) -> np.ndarray:
        """U[i, j, k] = ∂²⁰A_i/∂q_j∂q_k, shape (n, n, n, 4, 4) (Fu eq. 3.2-20)."""
        n, T, S, moves = self.n, self.transforms(q), self.twists(q), self.supports
        out = np.zeros((n, n, n, 4, 4))
        for i in range(n):
            path = np.flatnonzero(moves[i])  # base first: a parent is numbered before its child
            for j in path:
                for k in path:
                    lo, hi = min(j, k), max(j, k)
                    out[i, j, k] = S[lo] @ S[hi] @ T[i + 1]
        return out

    def U3(self, q: np.ndarray) -> np.ndarray:
        """U[i, j, k, l] = ∂³⁰A_i/∂q_j∂q_k∂q_l, shape (n, n, n, n, 4, 4).

        For revolute joints each derivative multiplies by its joint's twist, the nearest the base
        leftmost (S_a² for a repeated joint), the pattern of Fu's U_ijk carried one order further.
        """
        n, T, S, moves = self.n, self.transforms(q), self.twists(q), self.supports
        out = np.zeros((n, n, n, n, 4, 4))
        for i in range(n):
            path = np.flatnonzero(moves[i])
            for j in path:
                for k in path:
                    for m in path:
                        a, b, c = sorted((j, k, m))
                        out[i, j, k, m] = S[a] @ S[b] @ S[c] @ T[i + 1]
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
            for j in range(n):  # U2[j, i, m] is zero unless joints i and m both move link j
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
        """D(q) (n×n): D_ik = Σ_j Tr(U_jk J_j U_jiᵀ) over links j both joints move (kg m²)."""
        U, n, moves = self.U(q), self.n, self.supports
        D = np.zeros((n, n))
        for i in range(n):
            for k in range(n):
                D[i, k] = sum(
                    np.trace(U[j, k] @ self.J[j] @ U[j, i].T) for j in range(n)
                    if moves[j, i] and moves[j, k]
                )
        return D

    def coriolis_coefficients(self, q: np.ndarray) -> np.ndarray:
        """h_ikm = Σ_j Tr(U_jkm J_j U_jiᵀ) over links j joints i, k, m all move (kg m²).

        Shape (n, n, n).
        """
        U, U2, n, moves = self.U(q), self.U2(q), self.n, self.supports
        h = np.zeros((n, n, n))
        for i in range(n):
            for k in range(n):
                for m in range(n):
                    h[i, k, m] = sum(
                        np.trace(U2[j, k, m] @ self.J[j] @ U[j, i].T)
                        for j in range(n) if moves[j, i] and moves[j, k] and moves[j, m]
                    )
        return h

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis and centrifugal torques h_i = Σ_km h_ikm q̇_k q̇_m (N m)."""
        return np.einsum("ikm,k,m->i", self.coriolis_coefficients(q), qd, qd)

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Gravity torques c_i = Σ_j −m_j g U_ji r̄_j over links j joint i moves (N m)."""
        U, n, moves = self.U(q), self.n, self.supports
        g = np.append(self.gravity, 0.0)
        c = np.zeros(n)
        for i in range(n):
            for j in np.flatnonzero(moves[:, i]):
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
            V = np.einsum("pab,p->ab", U[i], qd)  # d⁰A_i/dt (U[i, p] = 0 off its path)
            K[i] = 0.5 * np.trace(V @ self.J[i] @ V.T)
            P[i] = -self.link_mass[i] * g @ T[i + 1] @ np.append(self.link_com[i], 1.0)
        return K, P


def check_parent(parent, n: int) -> np.ndarray:
    """Return an n-link tree's parent array (default serial), checked: −1 ≤ parent[i] < i."""
    if parent is None:
        return np.arange(-1, n - 1, dtype=np.int64)
    arr = np.asarray(parent)
    if arr.shape != (n,) or (arr.size and not np.issubdtype(arr.dtype, np.integer)):
        raise ValueError(f"parent = {parent!r}: allowed: {n} integers")
    arr = np.ascontiguousarray(arr, dtype=np.int64)
    for i, p in enumerate(arr):
        if not -1 <= p < i:
            raise ValueError(f"parent[{i}] = {p}: allowed: −1 (the base) to {i - 1} (a parent "
                             "is numbered before its child)")
    return arr


def check_placement(placement, n: int) -> np.ndarray:
    """Return the joints' fixed placements (default identity), checked as rigid transforms."""
    if placement is None:
        return np.tile(np.eye(4), (n, 1, 1))
    arr = np.ascontiguousarray(placement, dtype=float)
    if arr.shape != (n, 4, 4):
        raise ValueError(f"placement has shape {arr.shape}; allowed: ({n}, 4, 4)")
    for i, X in enumerate(arr):
        R = X[:3, :3]
        if (not np.all(np.isfinite(X)) or not np.allclose(R @ R.T, np.eye(3), atol=1e-9)
                or np.linalg.det(R) < 0 or not np.array_equal(X[3], [0.0, 0.0, 0.0, 1.0])):
            raise ValueError(f"placement[{i}]: allowed: a rigid transform [R p; 0 0 0 1] with "
                             "R a rotation")
    return arr
