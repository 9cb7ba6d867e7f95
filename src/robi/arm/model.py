"""The ROBI model: the thesis' bicycle as a 3-link revolute robot arm (lean, steer, wheel spin).

Frames, DH table and gravity follow ``robi-model.md`` §4.2–§5 (the recommended, physically
consistent reading): base frame 0 at the rear contact point with x0 vertical up, y0 to the right
and z0 forward along the ground line (the lean axis); gravity (−g, 0, 0) in frame 0.

    joint   variable  theta_offset  d                 a   alpha
    1 lean  χ         −π/2          w + R·tan α       0   −(π/2 + α)
    2 steer ψ         +π/2          R / cos α         0   +π/2
    3 wheel θ         0             0                 0   0

Positive senses in these DH frames: χ > 0 leans right, ψ > 0 turns the front of the wheel left,
θ̇ > 0 rolls forward. The model itself (its methods, runs, inputs and outputs) follows the one
sign convention of every model, steer positive to the right: ψ_model = −ψ_DH, converted at its
edge (:attr:`RobiModel.THESIS_SIGN`); ``model.reference`` and ``model.kernel`` are the chain in
its own DH coordinates. The wheelbase w only moves the chain along the lean axis and has no
effect on D, h, c or the energies (spec §4.3); it matters for drawing.

**A leaning rider** (a bicycle whose rider has a hip hinge, :mod:`robi.bicycle.rider`) makes the
chain a kinematic tree: a fourth joint, the rider lean φ (positive to the right, as the lean),
branches off link 1 (the rear part, which keeps the lower body) and carries the upper body; its
axis is the rear frame's roll axis through the hip. The hinge's spring and damper act on φ
(τ_φ = input − k φ − c φ̇), and ``rider_lean`` is a fourth actuator. The integrator then runs
the tree's own generated closed form (or the RNEA/CRBA kernels) on the tree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import ClassVar

import numpy as np

from robi.arm import _kernel, kernels
from robi.arm.chain import DHChain
from robi.arm.outputs import JOINTS, LINKS, RIDER_JOINT, RIDER_LINK, robi_run
from robi.arm.rhs import (
    ARM_FLOATS,
    ChainDynamics,
    ClosedFormDynamics,
    RiderClosedFormDynamics,
    arm_torques_into,
    dynamics_of,
    make_arm_work,
    pack_arms,
)
from robi.bicycle import Bicycle
from robi.bicycle.geometry import dh_frames_at_rest, to_frame
from robi.inputs import InputProgram
from robi.integrate import rk
from robi.integrate.checks import MESSAGES, finite
from robi.integrate.result import Run

__all__ = ["JOINTS", "LINKS", "RobiModel", "robi_dh_table"]


def robi_dh_table(wheel_radius: float, wheelbase: float, steer_axis_tilt: float,
                  fork_offset: float = 0.0) -> np.ndarray:
    """Return the 3×4 DH table (theta_offset rad, d m, a m, alpha rad) of spec §4.2.

    With the spec's zero fork offset e, d_1 = w + R·tan α and d_2 = R / cos α. ROBI adds a fork
    offset e (m, the axle ahead of the steer axis, perpendicular to it): the wheel centre is then
    d_2 = (R − e·sin α)/cos α up the axis and e forward of it, so a_2 = −e (x_2 points back-down
    at ψ = 0), and the trail becomes (R·sin α − e)/cos α.

    >>> robi_dh_table(0.355, 1.02, 0.0)[1].round(3).tolist()
    [1.571, 0.355, 0.0, 1.571]
    """
    R, w, alpha, e = wheel_radius, wheelbase, steer_axis_tilt, fork_offset
    trail = (R * math.sin(alpha) - e) / math.cos(alpha)
    return np.array(
        [
            [-math.pi / 2, w + trail, 0.0, -(math.pi / 2 + alpha)],
            [math.pi / 2, (R - e * math.sin(alpha)) / math.cos(alpha), 0.0 - e, math.pi / 2],
            [0.0, 0.0, 0.0, 0.0],
        ]
    )


def closed_form_parameters(chain: DHChain) -> np.ndarray:
    """Return the parameter vector of a generated ROBI kernel.

    For the three-joint chain (names: ``_kernel.PARAMETERS``) or the leaning rider's tree, the
    hip joint off link 1 with its placement (``_kernel.RIDER_PARAMETERS``). Raises ValueError
    if the chain lacks the structure the kernels were derived for.
    """
    dh = chain.dh
    structure = np.array([[-math.pi / 2], [math.pi / 2], [0.0]])
    rider = chain.n == 4 and tuple(chain.parent) == _kernel.RIDER_PARENT
    if (chain.n not in (3, 4) or not (rider or chain.is_serial)
            or not np.allclose(dh[:3, [0]], structure, atol=1e-15)
            or dh[0, 2] != 0 or dh[2, 2] != 0
            or not np.isclose(dh[1, 3], math.pi / 2) or dh[2, 1] != 0 or dh[2, 3] != 0
            or not np.array_equal(chain.placement[:3], np.tile(np.eye(4), (3, 1, 1)))
            or (rider and np.any(dh[3] != 0))):
        raise ValueError("not a ROBI-structured chain; use the RNEA/CRBA kernels")
    values = {"d1": dh[0, 1], "d2": dh[1, 1], "a2": dh[1, 2], "cos_alpha1": math.cos(dh[0, 3]),
              "sin_alpha1": math.sin(dh[0, 3]), "gx": chain.gravity[0], "gy": chain.gravity[1],
              "gz": chain.gravity[2]}
    for i in range(chain.n):
        values[f"m{i + 1}"] = chain.link_mass[i]
        for k, a in enumerate("xyz"):
            values[f"c{i + 1}{a}"] = chain.link_com[i, k]
        for ab, (r, c) in {"xx": (0, 0), "xy": (0, 1), "xz": (0, 2), "yy": (1, 1),
                           "yz": (1, 2), "zz": (2, 2)}.items():
            values[f"I{i + 1}{ab}"] = chain.link_inertia[i, r, c]
    if rider:
        X = chain.placement[3]
        for r in range(3):
            for c in range(3):
                values[f"X4_{r}{c}"] = X[r, c]
        for k, a in enumerate("xyz"):
            values[f"X4_{a}"] = X[k, 3]
    names = _kernel.RIDER_PARAMETERS if rider else _kernel.PARAMETERS
    return np.array([values[name] for name in names])


@dataclass(frozen=True)
class RobiModel:
    """The 3-link Lagrange–Euler bicycle built from a :class:`~robi.bicycle.Bicycle`.

    Holds constants only; every method takes the state explicitly (q = (χ, ψ, θ) rad,
    qd = rates rad/s, tau = (τ_χ, τ_ψ, τ_θ) N m), in the one sign convention: lean and steer
    positive to the right, θ̇ > 0 rolling forward. Methods use the compiled fast path
    (:mod:`robi.arm.kernels`); ``model.reference`` is the textbook L-E chain
    (:mod:`robi.arm.chain`) in the thesis' DH coordinates (steer positive to the left;
    :meth:`to_chain` converts). With a leaning rider (module docstring) there are four joints,
    q = (χ, ψ, θ, φ), and :attr:`joints`, :attr:`state` and :attr:`actuators` say so.

    >>> from robi.bicycle import load
    >>> m = RobiModel(load("thesis-2006"))
    >>> round(float(m.mass_matrix(np.zeros(3))[0, 0]), 5)
    10.19073
    """

    #: the model interface (robi.protocol.BicycleModel)
    kind: ClassVar[str] = "robi"
    title: ClassVar[str] = "ROBI: the thesis' bicycle as a 3-link robot arm (no ground contact)"
    messages: ClassVar[dict[int, str]] = MESSAGES
    #: ROBI balances with lean and steer torque (its steer alone cannot move a ground contact
    #: under it) and a lean integral (a component bicycle's mass is off its mid-plane)
    lqr_defaults: ClassVar[dict] = {"actuators": ("lean", "steer"),
                                    "Q": (1000.0, 10.0, 10.0, 1.0), "R": 1e-3, "integral": 1e4}
    #: a fixed PID on lean through the lean torque (gains N m/rad, N m s/rad, N m/(rad s))
    pid_defaults: ClassVar[dict] = {"kp": -2000.0, "kd": -300.0, "ki": -3000.0,
                                    "actuator": "lean"}
    default_fall_angle: ClassVar[float] = math.pi / 2

    #: the thesis' DH chain's (lean, steer, wheel) = THESIS_SIGN × the model's: the model follows
    #: the one sign convention (steer positive to the right), the chain's steer axis points up
    #: (positive to the left); every method converts at this edge
    THESIS_SIGN: ClassVar[np.ndarray] = np.array(_kernel.SIGN, dtype=float)

    bicycle: Bicycle
    dh: np.ndarray = field(init=False)
    link_mass: np.ndarray = field(init=False)
    link_com: np.ndarray = field(init=False)
    link_inertia: np.ndarray = field(init=False)
    gravity: np.ndarray = field(init=False)
    #: link i's parent (−1: the base): (−1, 0, 1) for the chain, (−1, 0, 1, 0) with a leaning rider
    parent: np.ndarray = field(init=False)
    #: each joint's fixed placement in its parent's DH frame (4×4; the hip hinge's is not I)
    placement: np.ndarray = field(init=False)
    #: the joints' torsional stiffness (N m/rad) and damping (N m s/rad): the hip hinge's
    stiffness: np.ndarray = field(init=False)
    damping: np.ndarray = field(init=False)
    reference: DHChain = field(init=False, repr=False)
    kernel: kernels.ChainKernel = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Build the chain's (or tree's) constants from the bicycle and its kernels."""
        b, geo = self.bicycle, self.bicycle.geometry
        dh = robi_dh_table(geo.wheel_radius, geo.wheelbase, geo.steer_axis_tilt, geo.fork_offset)
        links = list(b.links)
        placement = np.tile(np.eye(4), (3, 1, 1))
        parent = np.array([-1, 0, 1])
        spring = np.zeros((2, 3))
        if b.has_rider_hinge:  # the rider's upper body on a fourth joint, off the rear part
            links[0], upper = b.leaning_rider_links()
            links.append(upper)
            dh = np.vstack([dh, np.zeros(4)])
            parent = np.array([-1, 0, 1, 0])
            placement = np.concatenate([placement, b.rider_hinge_placement()[None]])
            hinge = b.rider.hinge
            spring = np.array([[0.0, 0.0, 0.0, hinge.stiffness], [0.0, 0.0, 0.0, hinge.damping]])
        values = {
            "dh": dh,
            "link_mass": np.array([link.mass for link in links]),
            "link_com": np.array([link.com for link in links]),
            "link_inertia": np.array([link.inertia_about_com() for link in links]),
            "gravity": np.array([-b.gravity, 0.0, 0.0]),
            "parent": parent,
            "placement": placement,
        }
        for k, v in {**values, "stiffness": spring[0], "damping": spring[1]}.items():
            v.setflags(write=False)
            object.__setattr__(self, k, v)
        chain = DHChain(**values)
        object.__setattr__(self, "reference", chain)
        object.__setattr__(self, "kernel", kernels.ChainKernel.from_chain(
            chain, closed_form=closed_form_parameters(chain)))

    @cached_property
    def bicycle_toml(self) -> str:
        """The bicycle as TOML text (stored in every result's metadata)."""
        return self.bicycle.to_toml()

    @property
    def n(self) -> int:
        """Number of joints: 3, or 4 with a leaning rider."""
        return self.reference.n

    @property
    def joints(self) -> tuple[str, ...]:
        """The joints' names in order: lean, steer, wheel (and rider_lean)."""
        return JOINTS + (RIDER_JOINT,) * (self.n - 3)

    @property
    def links(self) -> tuple[str, ...]:
        """The links' names in order: rear part, front part, front wheel (and upper body)."""
        return LINKS + (RIDER_LINK,) * (self.n - 3)

    @property
    def actuators(self) -> tuple[str, ...]:
        """The torque inputs (N m), one per joint: the joints' names."""
        return self.joints

    @property
    def state(self) -> tuple[str, ...]:
        """Names of y = [q, q̇]."""
        angles = ("lean", "steer", "wheel_angle", "rider_lean")[: self.n]
        return angles + tuple(f"{name}_rate" for name in self.joints)

    @property
    def state_units(self) -> tuple[str, ...]:
        """Units of y: rad, then rad/s."""
        return ("rad",) * self.n + ("rad/s",) * self.n

    @property
    def sign(self) -> np.ndarray:
        """The DH chain's joint values per the model's (:attr:`THESIS_SIGN`; φ alike)."""
        return np.concatenate([self.THESIS_SIGN, np.ones(self.n - 3)])

    @property
    def wheel_radius(self) -> float:
        """R (m): linear speed is R·θ̇."""
        return self.bicycle.geometry.wheel_radius

    def to_chain(self, x: np.ndarray) -> np.ndarray:
        """Convert joint values between the model's signs and the thesis' DH chain's.

        Angles, rates, accelerations or torques, shape (n,) or (m, n) for n joints; the same map
        both ways (the chain is :attr:`reference`).
        """
        x = np.asarray(x, dtype=float)
        n = self.n
        if x.shape[-1:] != (n,):
            raise ValueError(f"joint values have shape {x.shape}; allowed: ({n},) or (m, {n})")
        return x * self.sign

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """D(q), n×n (kg m²)."""
        s = self.sign
        return s[:, None] * self.kernel.mass_matrix(self.to_chain(q)) * s[None, :]

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """h(q, q̇): Coriolis and centrifugal torques (N m)."""
        return self.to_chain(self.kernel.bias(self.to_chain(q), self.to_chain(qd)))

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """c(q): gravity torques (N m)."""
        return self.to_chain(self.kernel.gravity_torque(self.to_chain(q)))

    def joint_springs(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Give the joints' spring and damper torques −k q − c q̇ (N m): the hip hinge's."""
        return -self.stiffness * np.asarray(q, float) - self.damping * np.asarray(qd, float)

    @property
    def has_arms(self) -> bool:
        """Whether the rider's arms tie its upper body to the handlebar."""
        return self.n == 4 and self.bicycle.has_rider_arms

    @cached_property
    def arms(self) -> np.ndarray:
        """The rider's arms packed for the right-hand side (:func:`robi.arm.rhs.pack_arms`).

        The shoulders in the upper body's frame (the hinge's), the grips in the front part's DH
        frame; all zero without arms.
        """
        if not self.has_arms:
            return np.zeros(ARM_FLOATS)
        b = self.bicycle
        shoulder, grip = b.rider_arm_points()
        mirror = np.array([1.0, -1.0, 1.0])  # design frame: y → −y
        origin, axes = b.rider_hinge_frame()
        o2, axes2 = dh_frames_at_rest(b.geometry)[1]
        arms = b.rider.hinge.arms
        return pack_arms(arms.stiffness, arms.damping, float(np.linalg.norm(shoulder - grip)),
                         np.array([to_frame(origin, axes, p) for p in (shoulder,
                                                                      shoulder * mirror)]),
                         np.array([to_frame(o2, axes2, p) for p in (grip, grip * mirror)]),
                         3, 1)

    def arm_torques(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Give the arms' joint torques (m, n; N m, the model's signs) and lengths (m, 2; m).

        At states Y = [q, q̇] (m, 2n); zeros without arms.
        """
        Y = np.atleast_2d(np.asarray(Y, float))
        tau, lengths = np.zeros((Y.shape[0], self.n)), np.zeros((Y.shape[0], 2))
        if self.has_arms:
            dyn, work = self.dynamics, make_arm_work()
            for k in range(Y.shape[0]):
                arm_torques_into(np.ascontiguousarray(Y[k]), dyn, tau[k], work)
                lengths[k] = work[0]
        return tau, lengths

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = D⁻¹(τ + τ_springs − h − c) (rad/s²), τ the actuators' torques.

        By the generated closed-form kernel the integrator uses (``robi.arm._kernel``; with a
        leaning rider, the tree's).
        """
        n = self.n
        q, qd, tau = self.kernel._q(q), self.kernel._q(qd), self.kernel._q(tau)
        out = np.zeros((1, 2 * n))  # the kernel takes and gives the model's signs
        kernel = _kernel.robi_forward_dynamics if n == 3 else _kernel.robi_rider_forward_dynamics
        y = np.concatenate([q, qd])
        kernel(y, tau + self.joint_springs(q, qd) + self.arm_torques(y)[0][0],
               self.kernel.closed_form, out, 0)
        return out[0, n:]

    def energies(self, q: np.ndarray, qd: np.ndarray) -> dict[str, np.ndarray | float]:
        """Kinetic and potential energy per link and in total (J).

        Returns a dict with ``kinetic`` (n,), ``potential`` (n,), ``spring`` (the hip
        hinge's ½ k φ², 0 without one), ``kinetic_total``, ``potential_total`` and ``total``.
        Potential energy is m·g·(height of the COM) above the ground (the base origin).
        """
        K, P = self.kernel.link_energies(self.to_chain(q), self.to_chain(qd))
        spring = float(0.5 * np.sum(self.stiffness * np.asarray(q, float) ** 2))
        if self.has_arms:  # the arms' springs
            lengths = self.arm_torques(np.concatenate([q, qd]))[1][0]
            spring += 0.5 * self.arms[0] * float(np.sum((lengths - self.arms[2]) ** 2))
        return {
            "kinetic": K,
            "potential": P,
            "spring": spring,
            "kinetic_total": float(K.sum()),
            "potential_total": float(P.sum()),
            "total": float(K.sum() + P.sum() + spring),
        }

    # ------------------------------------------------------------- the model interface ------
    @cached_property
    def dynamics(self) -> ChainDynamics | ClosedFormDynamics:
        """The compiled constants the integrator runs (the closed form, or the tree's)."""
        dyn = dynamics_of(self.kernel, self.sign, self.stiffness, self.damping)
        if isinstance(dyn, RiderClosedFormDynamics) and self.has_arms:
            ref = self.reference
            dyn = dyn._replace(arms=self.arms, dh=np.ascontiguousarray(ref.dh, dtype=float),
                               parent=np.ascontiguousarray(ref.parent, dtype=np.int64),
                               place=np.ascontiguousarray(ref.placement, dtype=float),
                               sign=np.ascontiguousarray(self.sign, dtype=float))
        return dyn

    @property
    def sensors(self) -> tuple[np.ndarray, float]:
        """State indices of lean, steer, their rates and θ̇; the speed per θ̇ (R, m).

        With a leaning rider its lean and lean rate follow.
        """
        n = self.n
        rider = [3, n + 3] if n == 4 else []
        return np.array([0, 1, n, n + 1, n + 2, *rider], dtype=np.int64), self.wheel_radius

    def initial_state(self, speed: float, lean: float = 0.0, steer: float = 0.0,
                      lean_rate: float = 0.0, steer_rate: float = 0.0) -> np.ndarray:
        """Give y = [q, q̇] (rad, rad/s) of a start at ``speed`` (m/s): θ̇ = speed / R.

        A leaning rider starts upright on the rear frame (φ = φ̇ = 0).
        """
        y = np.zeros(2 * self.n)
        y[[0, 1, self.n, self.n + 1, self.n + 2]] = (lean, steer, lean_rate, steer_rate,
                                                     speed / self.wheel_radius)
        return y

    def events(self, fall_angle: float) -> tuple[np.ndarray, np.ndarray]:
        """Return the terminal events: the fall, and a leaning rider's hip range.

        The fall is |lean| reaching ``fall_angle`` (rad, in (0, π]); a leaning rider's run also
        ends when |rider_lean| reaches its hip's ``range_of_motion`` (rad).
        """
        fall_angle = finite("fall_angle", fall_angle, 0.0, math.pi, lo_open=True, unit=" rad")
        if self.n == 4:
            return (np.array([fall_angle, self.bicycle.rider.hinge.range_of_motion]),
                    np.array([0, 3], dtype=np.int64))
        return np.array([fall_angle]), rk.LEAN_EVENT

    @property
    def event_words(self) -> tuple[str, ...]:
        """The terminal events' coordinates, in :meth:`events`' order (their end in words)."""
        return ("lean", "rider_lean") if self.n == 4 else ("lean",)

    def input_view(self, Y: np.ndarray) -> np.ndarray:
        """Return the state itself: [q, q̇] (the torque programs read joint i at i, n + i)."""
        return np.ascontiguousarray(Y)

    def jacobian(self, omega0: float) -> np.ndarray:
        """Give the exact 2n×2n Jacobian ∂f/∂y at upright with θ̇ = ω0 (rad/s), zero torques.

        From the L-E terms of the DH chain or tree (:meth:`robi.arm.chain.DHChain.linearisation`)
        and the hip hinge's spring and damper, in the model's signs; units 1/s and 1/s².
        """
        J0, J1, J2 = self._jacobian_in_omega
        w = float(omega0)
        return J0 + w * J1 + (w * w) * J2

    @cached_property
    def _jacobian_in_omega(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J0, J1, J2) with J(ω0) = J0 + ω0 J1 + ω0² J2, exactly.

        At upright the Jacobian is a quadratic in the wheel rate: the velocity terms of the
        L-E equations are quadratic in q̇ and their q̇-derivatives linear. Three evaluations
        of the textbook linearisation (at ω0 = 0, ±50 rad/s) give it at every speed at the cost
        of one multiply-add (a sweep of 300 speeds: 1.3 s → 3 ms).
        """
        n = self.n
        s = np.tile(self.sign, 2)

        def at(w: float) -> np.ndarray:
            rates = np.zeros(n)
            rates[2] = w
            return s[:, None] * self.reference.linearisation(np.zeros(n), rates,
                                                             np.zeros(n)) * s

        h = 50.0
        J0, Jp, Jm = at(0.0), at(h), at(-h)
        J1, J2 = (Jp - Jm) / (2 * h), ((Jp + Jm) / 2 - J0) / (h * h)
        if self.stiffness.any() or self.damping.any():  # q̈ += D⁻¹(−K q − C q̇): no ω0 in it
            Dinv = np.linalg.inv(self.mass_matrix(np.zeros(n)))
            J0[n:, :n] -= Dinv * self.stiffness[None, :]
            J0[n:, n:] -= Dinv * self.damping[None, :]
        if self.has_arms:  # the arms at rest: −k aᵀa q − c aᵀa q̇, a = ∂L/∂q (each arm's row)
            a = self.arm_lengthening()
            Dinv = np.linalg.inv(self.mass_matrix(np.zeros(n)))
            J0[n:, :n] -= Dinv @ (self.arms[0] * a.T @ a)
            J0[n:, n:] -= Dinv @ (self.arms[1] * a.T @ a)
        return J0, J1, J2

    def arm_lengthening(self) -> np.ndarray:
        """∂L/∂q (2×n, m/rad; the model's signs) of the right and left arms at rest.

        From the tree's twists: a point p of link i moves by ∂p/∂q_j = S_j p for the joints j
        that carry link i.
        """
        ref, arms = self.reference, self.arms
        T, S, moves = ref.transforms(np.zeros(self.n)), ref.twists(np.zeros(self.n)), \
            ref.supports
        ls, lg = int(arms[15]), int(arms[16])
        out = np.zeros((2, self.n))
        for side in range(2):
            rs = np.append(arms[3 + 6 * side:6 + 6 * side], 1.0)
            rg = np.append(arms[6 + 6 * side:9 + 6 * side], 1.0)
            ps, pg = T[ls + 1] @ rs, T[lg + 1] @ rg
            e = (ps - pg)[:3] / np.linalg.norm((ps - pg)[:3])
            for j in range(self.n):
                dps = (S[j] @ ps)[:3] if moves[ls, j] else np.zeros(3)
                dpg = (S[j] @ pg)[:3] if moves[lg, j] else np.zeros(3)
                out[side, j] = e @ (dps - dpg) * self.sign[j]
        return out

    def reference_accelerations(self, q: np.ndarray, qd: np.ndarray,
                                tau: np.ndarray) -> np.ndarray:
        """Give q̈ (rad/s²) of the textbook Lagrange–Euler chain (:attr:`reference`).

        An independent right-hand side for checks (``engine="reference"`` of
        :func:`robi.simulation.simulate`): joint angles ``q`` (rad), rates ``qd`` (rad/s) and
        the input torques ``tau`` (N m) in this model's signs, the joint springs added.
        """
        tau = np.asarray(tau, float) + self.joint_springs(q, qd)
        to_chain = self.to_chain
        return to_chain(self.reference.forward_dynamics(to_chain(q), to_chain(qd),
                                                        to_chain(tau)))

    def linearise(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Return (A, B) about upright at ``speed`` (m/s; θ̇ = speed/R).

        On x = (lean, steer, rates): 4×4 and 4×3; with a leaning rider on x = (lean, steer,
        rider lean, their rates), 6×6 and 6×4 (u = the :attr:`actuators`). B's wheel column is
        zero (speed is decoupled at first order).
        """
        n = self.n
        J = self.jacobian(speed / self.wheel_radius)
        angles = [i for i in range(n) if i != 2]  # the wheel angle is cyclic
        idx = angles + [n + i for i in angles]
        m = len(angles)
        B = np.zeros((2 * m, n))
        B[m:, angles] = np.linalg.inv(self.mass_matrix(np.zeros(n)))[np.ix_(angles, angles)]
        return J[np.ix_(idx, idx)], B

    def outputs(self, T: np.ndarray, Y: np.ndarray, program: InputProgram, run: dict,
                torques: np.ndarray | None = None) -> Run:
        """Every output of spec §3 (:func:`robi.arm.outputs.robi_run`)."""
        return robi_run(self, T, Y, program, run, torques)

    def with_bicycle(self, bicycle: Bicycle) -> RobiModel:
        """ROBI of another bicycle."""
        return RobiModel(bicycle)

    def describe(self) -> str:
        """Return a text report: DH table, link masses, COMs, inertias, D and c at upright."""
        lines = [f"ROBI model of bicycle {self.bicycle.name!r}", "", "DH table (standard DH):"]
        w = max(len(name) for name in self.joints)
        lines.append(f"  {'joint':<{w}} {'theta_offset/rad':>16} {'d/m':>10} {'a/m':>8} "
                     f"{'alpha/rad':>10}")
        for name, row in zip(self.joints, self.dh, strict=True):
            lines.append(f"  {name:<{w}} {row[0]:16.6f} {row[1]:10.6f} {row[2]:8.4f} "
                         f"{row[3]:10.6f}")
        if self.n > 3:
            X = self.placement[3]
            k, c = self.stiffness[3], self.damping[3]
            lines += ["", "Leaning rider: the upper body on a hip hinge off the rear part "
                      f"(stiffness k = {k:g} N m/rad, damping c = {c:g} N m s/rad);",
                      "  the hinge frame in DH frame 1: origin "
                      f"({', '.join(f'{v:.4f}' for v in X[:3, 3])}) m, axis (its z) "
                      f"({', '.join(f'{v:.4f}' for v in X[:3, 2])})"]
        lines += ["", "Links (COM in own DH frame; inertia tensor about the COM in DH axes; robi "
                  "bicycle show also gives the moments about the frame origin):"]
        for i, name in enumerate(self.links):
            com = ", ".join(f"{v:.4f}" for v in self.link_com[i])
            lines.append(f"  {name}: mass {self.link_mass[i]:.4f} kg, COM ({com}) m")
            for row in self.link_inertia[i]:
                lines.append("    [" + "  ".join(f"{v:10.5f}" for v in row) + "] kg m²")
        q0 = np.zeros(self.n)
        lines += ["", "At upright (q = 0; model signs: lean and steer positive to the right):",
                  "  D(0) / kg m² ="]
        for row in self.mass_matrix(q0):
            lines.append("    [" + "  ".join(f"{v:10.5f}" for v in row) + "]")
        c = ", ".join(f"{v:.5f}" for v in self.gravity_torque(q0))
        lines.append(f"  c(0) = ({c}) N m")
        lines.append(f"  gravity = ({', '.join(f'{v:g}' for v in self.gravity)}) m/s² in frame 0")
        return "\n".join(lines)

