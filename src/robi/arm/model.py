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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import ClassVar

import numpy as np

from robi.arm import _kernel, kernels
from robi.arm.chain import DHChain
from robi.arm.outputs import JOINTS, LINKS, robi_run
from robi.arm.rhs import ChainDynamics, ClosedFormDynamics, dynamics_of
from robi.bicycle import Bicycle
from robi.inputs import InputProgram
from robi.integrate import rk
from robi.integrate._common import MESSAGES, finite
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
    """Return the parameter vector of the generated ROBI kernel (names: ``_kernel.PARAMETERS``).

    Raises ValueError if the chain lacks the ROBI structure the kernel was derived for.
    """
    dh = chain.dh
    structure = np.array([[-math.pi / 2], [math.pi / 2], [0.0]])
    if (chain.n != 3 or not chain.is_serial
            or not np.allclose(dh[:, [0]], structure, atol=1e-15)
            or dh[0, 2] != 0 or dh[2, 2] != 0
            or not np.isclose(dh[1, 3], math.pi / 2) or dh[2, 1] != 0 or dh[2, 3] != 0):
        raise ValueError("not a ROBI-structured chain; use the RNEA/CRBA kernels")
    values = {"d1": dh[0, 1], "d2": dh[1, 1], "a2": dh[1, 2], "cos_alpha1": math.cos(dh[0, 3]),
              "sin_alpha1": math.sin(dh[0, 3]), "gx": chain.gravity[0], "gy": chain.gravity[1],
              "gz": chain.gravity[2]}
    for i in range(3):
        values[f"m{i + 1}"] = chain.link_mass[i]
        for k, a in enumerate("xyz"):
            values[f"c{i + 1}{a}"] = chain.link_com[i, k]
        for ab, (r, c) in {"xx": (0, 0), "xy": (0, 1), "xz": (0, 2), "yy": (1, 1),
                           "yz": (1, 2), "zz": (2, 2)}.items():
            values[f"I{i + 1}{ab}"] = chain.link_inertia[i, r, c]
    return np.array([values[name] for name in _kernel.PARAMETERS])


@dataclass(frozen=True)
class RobiModel:
    """The 3-link Lagrange–Euler bicycle built from a :class:`~robi.bicycle.Bicycle`.

    Holds constants only; every method takes the state explicitly (q = (χ, ψ, θ) rad,
    qd = rates rad/s, tau = (τ_χ, τ_ψ, τ_θ) N m), in the one sign convention: lean and steer
    positive to the right, θ̇ > 0 rolling forward. Methods use the compiled fast path
    (:mod:`robi.arm.kernels`); ``model.reference`` is the textbook L-E chain
    (:mod:`robi.arm.chain`) in the thesis' DH coordinates (steer positive to the left;
    :meth:`to_chain` converts).

    >>> from robi.bicycle import load
    >>> m = RobiModel(load("thesis-2006"))
    >>> round(float(m.mass_matrix(np.zeros(3))[0, 0]), 5)
    10.19073
    """

    #: the model interface (robi.protocol.BicycleModel)
    kind: ClassVar[str] = "robi"
    title: ClassVar[str] = "ROBI: the thesis' bicycle as a 3-link robot arm (no ground contact)"
    state: ClassVar[tuple[str, ...]] = ("lean", "steer", "wheel_angle", "lean_rate",
                                        "steer_rate", "wheel_rate")
    state_units: ClassVar[tuple[str, ...]] = ("rad", "rad", "rad", "rad/s", "rad/s", "rad/s")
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
    reference: DHChain = field(init=False, repr=False)
    kernel: kernels.ChainKernel = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Build the chain's constants from the bicycle (read-only arrays) and its kernels."""
        b, geo = self.bicycle, self.bicycle.geometry
        values = {
            "dh": robi_dh_table(geo.wheel_radius, geo.wheelbase, geo.steer_axis_tilt,
                                geo.fork_offset),
            "link_mass": np.array([link.mass for link in b.links]),
            "link_com": np.array([link.com for link in b.links]),
            "link_inertia": np.array([link.inertia_about_com() for link in b.links]),
            "gravity": np.array([-b.gravity, 0.0, 0.0]),
        }
        for k, v in values.items():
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
        """Number of joints (3)."""
        return 3

    @property
    def wheel_radius(self) -> float:
        """R (m): linear speed is R·θ̇."""
        return self.bicycle.geometry.wheel_radius

    def to_chain(self, x: np.ndarray) -> np.ndarray:
        """Convert joint values between the model's signs and the thesis' DH chain's.

        Angles, rates, accelerations or torques, shape (3,) or (n, 3); the same map both ways
        (the chain is :attr:`reference`).
        """
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (3,):
            raise ValueError(f"joint values have shape {x.shape}; allowed: (3,) or (n, 3)")
        return x * self.THESIS_SIGN

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """D(q), 3×3 (kg m²)."""
        s = self.THESIS_SIGN
        return s[:, None] * self.kernel.mass_matrix(self.to_chain(q)) * s[None, :]

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """h(q, q̇): Coriolis and centrifugal torques (N m)."""
        return self.to_chain(self.kernel.bias(self.to_chain(q), self.to_chain(qd)))

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """c(q): gravity torques (N m)."""
        return self.to_chain(self.kernel.gravity_torque(self.to_chain(q)))

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = D⁻¹(τ − h − c) (rad/s²).

        By the generated closed-form kernel the integrator uses (``robi.arm._kernel``).
        """
        out = np.zeros((1, 6))  # the kernel takes and gives the model's signs
        y = np.concatenate([self.kernel._q(q), self.kernel._q(qd)])
        _kernel.robi_forward_dynamics(y, self.kernel._q(tau), self.kernel.closed_form, out, 0)
        return out[0, 3:]

    def energies(self, q: np.ndarray, qd: np.ndarray) -> dict[str, np.ndarray | float]:
        """Kinetic and potential energy per link and in total (J).

        Returns a dict with ``kinetic`` (3,), ``potential`` (3,), ``kinetic_total``,
        ``potential_total`` and ``total``. Potential energy is m·g·(height of the COM) above
        the ground (the base origin).
        """
        K, P = self.kernel.link_energies(self.to_chain(q), self.to_chain(qd))
        return {
            "kinetic": K,
            "potential": P,
            "kinetic_total": float(K.sum()),
            "potential_total": float(P.sum()),
            "total": float(K.sum() + P.sum()),
        }

    # ------------------------------------------------------------- the model interface ------
    @cached_property
    def dynamics(self) -> ChainDynamics | ClosedFormDynamics:
        """The compiled constants the integrator runs (the closed form)."""
        return dynamics_of(self.kernel)

    @property
    def sensors(self) -> tuple[np.ndarray, float]:
        """State indices of lean, steer, their rates and θ̇; the speed per θ̇ (R, m)."""
        return np.array([0, 1, 3, 4, 5], dtype=np.int64), self.wheel_radius

    def initial_state(self, speed: float, lean: float = 0.0, steer: float = 0.0,
                      lean_rate: float = 0.0, steer_rate: float = 0.0) -> np.ndarray:
        """Give y = [q, q̇] (rad, rad/s) of a start at ``speed`` (m/s): θ̇ = speed / R."""
        return np.array([lean, steer, 0.0, lean_rate, steer_rate, speed / self.wheel_radius])

    def events(self, fall_angle: float) -> tuple[np.ndarray, np.ndarray]:
        """Return the fall: |lean| reaching ``fall_angle`` (rad, in (0, π])."""
        fall_angle = finite("fall_angle", fall_angle, 0.0, math.pi, lo_open=True, unit=" rad")
        return np.array([fall_angle]), rk.LEAN_EVENT

    def input_view(self, Y: np.ndarray) -> np.ndarray:
        """Return the state itself: [q, q̇]."""
        return np.ascontiguousarray(Y)

    def jacobian(self, omega0: float) -> np.ndarray:
        """Give the exact 6×6 Jacobian ∂f/∂y at upright with θ̇ = ω0 (rad/s), zero torques.

        From the L-E terms of the DH chain (:meth:`robi.arm.chain.DHChain.linearisation`), in the
        model's signs; units 1/s and 1/s².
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
        s = np.tile(self.THESIS_SIGN, 2)

        def at(w: float) -> np.ndarray:
            rates = np.array([0.0, 0.0, w])
            return s[:, None] * self.reference.linearisation(np.zeros(3), rates,
                                                             np.zeros(3)) * s

        h = 50.0
        J0, Jp, Jm = at(0.0), at(h), at(-h)
        return J0, (Jp - Jm) / (2 * h), ((Jp + Jm) / 2 - J0) / (h * h)

    def linearise(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Return (A, B) about upright at ``speed`` (m/s; θ̇ = speed/R) on (lean, steer, rates).

        B's wheel column is zero (speed is decoupled at first order).
        """
        J = self.jacobian(speed / self.wheel_radius)
        idx = [0, 1, 3, 4]
        B = np.zeros((4, 3))
        B[2:, :2] = np.linalg.inv(self.mass_matrix(np.zeros(3)))[:2, :2]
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
        lines.append(f"  {'joint':<6} {'theta_offset/rad':>16} {'d/m':>10} {'a/m':>8} "
                     f"{'alpha/rad':>10}")
        for name, row in zip(JOINTS, self.dh, strict=True):
            lines.append(f"  {name:<6} {row[0]:16.6f} {row[1]:10.6f} {row[2]:8.4f} {row[3]:10.6f}")
        lines += ["", "Links (COM in own DH frame; inertia tensor about the COM in DH axes; robi "
                  "bicycle show also gives the moments about the frame origin):"]
        for i, name in enumerate(LINKS):
            com = ", ".join(f"{v:.4f}" for v in self.link_com[i])
            lines.append(f"  {name}: mass {self.link_mass[i]:.4f} kg, COM ({com}) m")
            for row in self.link_inertia[i]:
                lines.append("    [" + "  ".join(f"{v:10.5f}" for v in row) + "] kg m²")
        q0 = np.zeros(3)
        lines += ["", "At upright (q = 0; model signs: lean and steer positive to the right):",
                  "  D(0) / kg m² ="]
        for row in self.mass_matrix(q0):
            lines.append("    [" + "  ".join(f"{v:10.5f}" for v in row) + "]")
        c = ", ".join(f"{v:.5f}" for v in self.gravity_torque(q0))
        lines.append(f"  c(0) = ({c}) N m")
        lines.append(f"  gravity = ({', '.join(f'{v:g}' for v in self.gravity)}) m/s² in frame 0")
        return "\n".join(lines)

