"""Linearised Whipple bicycle: Meijaard, Papadopoulos, Ruina & Schwab (2007), Appendix A.

M q̈ + v C1 q̇ + (g K0 + v² K2) q = f, with q = (φ rear-frame roll, δ steer) in rad, f = (roll
torque, steer torque) in N m, v the forward speed (m/s). The 25 benchmark parameters use the
paper's names and frame (x forward, y right, z down; origin at the rear contact; inertias about
each body's mass centre in those axes, products as printed). Everything here is vectorised over
speed.

**A leaning rider** (:class:`UpperBodyParameters`) extends the set: the rear body B holds an
upper body U (mass m_U, centre (x_U, z_U), inertia I_U) on a hip hinge whose axis is the rear
frame's roll axis (x) at height z_h; a locked hinge gives back B. With q = (φ, δ, φ_r), φ_r the
upper body's lean relative to the rear frame (positive right), the matrices become 3×3, and
the hinge adds its stiffness k and damping c (N m/rad, N m s/rad) to the third equation:
M q̈ + (v C1 + C_h) q̇ + (g K0 + v² K2 + K_h) q = f, f = (roll, steer, rider's hip torque).

The third row and column, derived for this module (the upper body's rotation about the hinge
axis and the moments about the roll and yaw axes of its inertial forces, with Meijaard's yaw
rate ψ̇ = (v δ + c δ̇) cos λ / w; B's own terms stay Meijaard's, with U included), with
z_r = z_U − z_h (the mass centre above the hinge is negative), Ī = I_Uxz − m_U x_U z_r,
μ = (c/w) cos λ and ν = cos λ / w:

- M: M_φr = I_Uxx + m_U z_U z_r, M_δr = μ Ī, M_rr = I_Uxx + m_U z_r²;
- K0: K0_φr = K0_rφ = K0_rr = m_U z_r, K0_δr = K0_rδ = 0 (U's weight has no yaw moment and
  the pitch, second order in φ and δ, does not involve φ_r);
- C1: C1_rδ = ν Ī − μ m_U z_r, the rest of the third row and column zero;
- K2: K2_rδ = −ν m_U z_r, the rest zero.

The tests hold these to the numerical linearisation of the nonlinear model (:mod:`robi.whipple
.nonlinear`, whose rider comes from a separate Kane derivation) to 1e-8.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
from pydantic import BaseModel, Field

from robi.bicycle.bodies import MassProperties, subtract
from robi.bicycle.geometry import STRICT
from robi.bicycle.rider import physical_inertia_problem

__all__ = ["BenchmarkParameters", "LinearWhipple", "UpperBodyParameters", "benchmark_parameters",
           "eigenvalues", "label_modes", "lower_body"]

Pos = Field(gt=0.0)


class BenchmarkParameters(BaseModel):
    """The 25 parameters of Meijaard et al. (2007), Table 1 (SI units, rad)."""

    model_config = STRICT
    w: float = Field(gt=0.0, description="wheelbase (m)")
    c: float = Field(description="trail (m)")
    lam: float = Field(gt=-math.pi / 2, lt=math.pi / 2, description="steer axis tilt λ (rad)")
    g: float = Field(gt=0.0, description="gravity (N/kg)")
    rR: float = Field(gt=0.0, description="rear wheel radius (m)")
    mR: float = Field(gt=0.0, description="rear wheel mass (kg)")
    IRxx: float = Field(gt=0.0, description="rear wheel diametral inertia (kg m²)")
    IRyy: float = Field(gt=0.0, description="rear wheel axial inertia (kg m²)")
    xB: float = Field(description="rear body mass centre x (m)")
    zB: float = Field(description="rear body mass centre z, down (m)")
    mB: float = Field(gt=0.0, description="rear body and frame mass (kg)")
    IBxx: float = Field(gt=0.0)
    IByy: float = Field(gt=0.0)
    IBzz: float = Field(gt=0.0)
    IBxz: float = 0.0
    xH: float = Field(description="front frame mass centre x (m)")
    zH: float = Field(description="front frame mass centre z, down (m)")
    mH: float = Field(gt=0.0, description="front frame mass (kg)")
    IHxx: float = Field(gt=0.0)
    IHyy: float = Field(gt=0.0)
    IHzz: float = Field(gt=0.0)
    IHxz: float = 0.0
    rF: float = Field(gt=0.0, description="front wheel radius (m)")
    mF: float = Field(gt=0.0, description="front wheel mass (kg)")
    IFxx: float = Field(gt=0.0, description="front wheel diametral inertia (kg m²)")
    IFyy: float = Field(gt=0.0, description="front wheel axial inertia (kg m²)")


class ArmParameters(BaseModel):
    """A leaning rider's arms: a spring–damper from each shoulder to its grip (benchmark axes).

    The right shoulder (on the upper body) and right grip (on the front frame) at rest, from
    the rear contact (m; y right, z down), the left ones their mirror images; each arm's
    stiffness ``k`` (N/m) and damping ``c`` (N s/m), with no force at rest.
    """

    model_config = STRICT
    k: float = Field(ge=0.0, le=1e7, description="each arm's stiffness (N/m)")
    c: float = Field(0.0, ge=0.0, le=1e5, description="each arm's damping (N s/m)")
    xS: float
    yS: float = Field(description="right shoulder y (m), > 0 (right)")
    zS: float
    xG: float
    yG: float = Field(description="right grip y (m), > 0 (right)")
    zG: float

    @property
    def shoulder(self) -> np.ndarray:
        """The right shoulder at rest (m, benchmark axes)."""
        return np.array([self.xS, self.yS, self.zS])

    @property
    def grip(self) -> np.ndarray:
        """The right grip at rest (m, benchmark axes)."""
        return np.array([self.xG, self.yG, self.zG])

    @property
    def rest_length(self) -> float:
        """Each arm's length at rest (m)."""
        return float(np.linalg.norm(self.shoulder - self.grip))


class UpperBodyParameters(BaseModel):
    """A leaning rider's upper body U, part of the rear body B, on a hip hinge (benchmark axes).

    Inertias about U's mass centre in the benchmark axes at rest (kg m², products as in
    :class:`BenchmarkParameters`); positions from the rear contact (m, z down). The hinge axis is
    the rear frame's roll axis (x) through (·, 0, z_h). ``k`` and ``c`` are the hinge's stiffness
    and damping.
    """

    model_config = STRICT
    mU: float = Field(gt=0.0, description="upper-body mass (kg), less than the rear body's")
    xU: float = Field(description="upper-body mass centre x (m)")
    zU: float = Field(description="upper-body mass centre z, down (m)")
    IUxx: float = Field(gt=0.0, description="upper-body inertia Ixx (kg m²)")
    IUyy: float = Field(gt=0.0, description="upper-body inertia Iyy (kg m²)")
    IUzz: float = Field(gt=0.0, description="upper-body inertia Izz (kg m²)")
    IUxz: float = Field(0.0, description="upper-body inertia product Ixz (kg m²)")
    zh: float = Field(description="hinge axis height z, down (m)")
    k: float = Field(0.0, ge=0.0, le=1e10, description="hinge stiffness (N m/rad)")
    c: float = Field(0.0, ge=0.0, le=1e6, description="hinge damping (N m s/rad)")
    arms: ArmParameters | None = Field(None, description="shoulders to grips")


def lower_body(p: BenchmarkParameters, u: UpperBodyParameters
               ) -> tuple[float, float, float, np.ndarray]:
    """Give the rear body B less the upper body U, checked to be a physical body.

    (mass kg, x m, z m, inertia 3×3 kg m² about its mass centre, benchmark axes); ValueError,
    naming the field, where it is not a body.
    """
    def body(m, x, z, ixx, iyy, izz, ixz):
        return MassProperties(m, np.array([x, 0.0, z]),
                              np.array([[ixx, 0.0, ixz], [0.0, iyy, 0.0], [ixz, 0.0, izz]]))

    if not u.mU < p.mB:
        raise ValueError(f"rider.mU = {u.mU!r} kg: allowed: less than the rear body's mB = "
                         f"{p.mB!r} kg")
    low = subtract(body(p.mB, p.xB, p.zB, p.IBxx, p.IByy, p.IBzz, p.IBxz),
                   body(u.mU, u.xU, u.zU, u.IUxx, u.IUyy, u.IUzz, u.IUxz))
    problem = physical_inertia_problem(low.inertia)
    if problem:
        raise ValueError(f"rider: the rear body less the upper body would not be a physical "
                         f"body: {problem}")
    return low.mass, float(low.com[0]), float(low.com[2]), low.inertia


def benchmark_parameters() -> BenchmarkParameters:
    """Give the benchmark bicycle's published, exact parameters (Meijaard et al. 2007, Tab. 1)."""
    path = Path(__file__).with_name("meijaard2007.json")
    return BenchmarkParameters(**json.loads(path.read_text(encoding="utf-8")))


@dataclass(frozen=True)
class LinearWhipple:
    """M, C1, K0, K2 of the linearised Whipple bicycle from the benchmark parameters.

    >>> bike = LinearWhipple(benchmark_parameters())
    >>> round(bike.weave_speed, 6), round(bike.capsize_speed, 6)
    (4.292383, 6.024262)
    """

    p: BenchmarkParameters
    #: a leaning rider's upper body (the matrices are then 3×3, module docstring)
    rider: UpperBodyParameters | None = None

    @property
    def n(self) -> int:
        """Number of coordinates: 2 (φ, δ), or 3 (φ, δ, φ_r) with a leaning rider."""
        return 2 if self.rider is None else 3

    @cached_property
    def hinge(self) -> tuple[np.ndarray, np.ndarray]:
        """Give (K_h, C_h): the hip hinge's stiffness and damping, and the arms'.

        n×n; zero without a rider.
        """
        K, C = np.zeros((self.n, self.n)), np.zeros((self.n, self.n))
        if self.rider is not None:
            K[2, 2], C[2, 2] = self.rider.k, self.rider.c
            if self.rider.arms is not None:
                a = self.arm_lengthening
                arms = self.rider.arms
                K += arms.k * a.T @ a  # ½ k Σ (a_i·q)²: each arm's stretch is linear in q
                C += arms.c * a.T @ a
        return K, C

    @cached_property
    def arm_lengthening(self) -> np.ndarray:
        """∂L/∂(φ, δ, φ_r) of the right and left arms at rest (2×3, m/rad).

        The shoulder turns with the roll about the ground line and with the rider's lean about
        the hinge axis; the grip with the roll and with the steer about the steer axis (through
        the ground point w + c ahead); the roll turns both together and changes no length.
        """
        u, p = self.rider, self.p
        sl, cl = math.sin(p.lam), math.cos(p.lam)
        x = np.array([1.0, 0.0, 0.0])
        steer = np.array([sl, 0.0, cl])  # down the steer axis (z down): δ positive right
        out = np.zeros((2, 3))
        for row, side in enumerate((1.0, -1.0)):
            s = u.arms.shoulder * [1.0, side, 1.0]
            g = u.arms.grip * [1.0, side, 1.0]
            e = (s - g) / np.linalg.norm(s - g)
            roll = np.cross(x, s) - np.cross(x, g)
            out[row, 0] = e @ roll
            out[row, 1] = -e @ np.cross(steer, g - np.array([p.w + p.c, 0.0, 0.0]))
            out[row, 2] = e @ np.cross(x, s - np.array([0.0, 0.0, u.zh]))
        return out

    @cached_property
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(M, C1, K0, K2), each 2×2 (Appendix A of the paper), or 3×3 with a leaning rider."""
        M, C1, K0, K2 = self._benchmark_matrices
        if self.rider is None:
            return M, C1, K0, K2
        u, p = self.rider, self.p
        cl = math.cos(p.lam)
        mu, nu = p.c / p.w * cl, cl / p.w
        zr = u.zU - u.zh
        Ibar = u.IUxz - u.mU * u.xU * zr
        out = [np.zeros((3, 3)) for _ in range(4)]
        for big, small in zip(out, (M, C1, K0, K2), strict=True):
            big[:2, :2] = small
        M3, C3, K03, K23 = out
        M3[0, 2] = M3[2, 0] = u.IUxx + u.mU * u.zU * zr
        M3[1, 2] = M3[2, 1] = mu * Ibar
        M3[2, 2] = u.IUxx + u.mU * zr**2
        K03[0, 2] = K03[2, 0] = K03[2, 2] = u.mU * zr
        C3[2, 1] = nu * Ibar - mu * u.mU * zr
        K23[2, 1] = -nu * u.mU * zr
        return M3, C3, K03, K23

    @cached_property
    def _benchmark_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(M, C1, K0, K2), each 2×2, Appendix A of the paper (B with any rider in it)."""
        p = self.p
        sl, cl = math.sin(p.lam), math.cos(p.lam)
        mT = p.mR + p.mB + p.mH + p.mF
        xT = (p.xB * p.mB + p.xH * p.mH + p.w * p.mF) / mT
        zT = (-p.rR * p.mR + p.zB * p.mB + p.zH * p.mH - p.rF * p.mF) / mT
        ITxx = (p.IRxx + p.IBxx + p.IHxx + p.IFxx + p.mR * p.rR**2 + p.mB * p.zB**2
                + p.mH * p.zH**2 + p.mF * p.rF**2)
        ITxz = p.IBxz + p.IHxz - p.mB * p.xB * p.zB - p.mH * p.xH * p.zH + p.mF * p.w * p.rF
        IRzz, IFzz = p.IRxx, p.IFxx  # axisymmetric wheels
        ITzz = IRzz + p.IBzz + p.IHzz + IFzz + p.mB * p.xB**2 + p.mH * p.xH**2 + p.mF * p.w**2
        mA = p.mH + p.mF
        xA = (p.xH * p.mH + p.w * p.mF) / mA
        zA = (p.zH * p.mH - p.rF * p.mF) / mA
        IAxx = p.IHxx + p.IFxx + p.mH * (p.zH - zA) ** 2 + p.mF * (p.rF + zA) ** 2
        IAxz = p.IHxz - p.mH * (p.xH - xA) * (p.zH - zA) + p.mF * (p.w - xA) * (p.rF + zA)
        IAzz = p.IHzz + IFzz + p.mH * (p.xH - xA) ** 2 + p.mF * (p.w - xA) ** 2
        uA = (xA - p.w - p.c) * cl - zA * sl
        IAll = mA * uA**2 + IAxx * sl**2 + 2 * IAxz * sl * cl + IAzz * cl**2
        IAlx = -mA * uA * zA + IAxx * sl + IAxz * cl
        IAlz = mA * uA * xA + IAxz * sl + IAzz * cl
        mu = p.c / p.w * cl
        SR, SF = p.IRyy / p.rR, p.IFyy / p.rF
        ST = SR + SF
        SA = mA * uA + mu * mT * xT
        M = np.array([[ITxx, IAlx + mu * ITxz], [IAlx + mu * ITxz, IAll + 2 * mu * IAlz
                                                  + mu**2 * ITzz]])
        K0 = np.array([[mT * zT, -SA], [-SA, -SA * sl]])
        K2 = np.array([[0.0, (ST - mT * zT) / p.w * cl], [0.0, (SA + SF * sl) / p.w * cl]])
        C1 = np.array([[0.0, mu * ST + SF * cl + ITxz / p.w * cl - mu * mT * zT],
                       [-(mu * ST + SF * cl), IAlz / p.w * cl + mu * (SA + ITzz / p.w * cl)]])
        return M, C1, K0, K2

    def state_matrix(self, v: np.ndarray | float) -> np.ndarray:
        """A(v) for x = (φ, δ, φ̇, δ̇): shape (..., 4, 4) for speeds of shape (...) (m/s).

        With a leaning rider x = (φ, δ, φ_r, φ̇, δ̇, φ̇_r), shape (..., 6, 6).
        """
        M, C1, K0, K2 = self.matrices
        Kh, Ch = self.hinge
        n = self.n
        v = np.asarray(v, float)
        Minv = np.linalg.inv(M)
        K = self.p.g * K0 + v[..., None, None] ** 2 * K2 + Kh
        A = np.zeros((*v.shape, 2 * n, 2 * n))
        A[..., :n, n:] = np.eye(n)
        A[..., n:, :n] = -Minv @ K
        A[..., n:, n:] = -(v[..., None, None] * (Minv @ C1) + Minv @ Ch)
        return A

    def eigenvalues(self, v: np.ndarray | float) -> np.ndarray:
        """Eigenvalues (1/s) of A(v), shape (..., 2n), sorted by real part then imaginary part."""
        ev = np.linalg.eigvals(self.state_matrix(v))
        order = np.lexsort((ev.imag, ev.real), axis=-1)
        return np.take_along_axis(ev, order, axis=-1)

    def mode_names(self, v: float) -> list[str]:
        """Name each eigenvalue of :meth:`eigenvalues` at speed ``v`` (m/s), in its order.

        Weave, castering and capsize as :func:`label_modes` names them; with a leaning rider
        the rider's own mode first — the eigenvalue (or pair) whose eigenvector lies most in the
        rider's lean (its share of the three angles) — then the bicycle's among the rest.
        """
        A = self.state_matrix(v)
        ev, vec = np.linalg.eig(A)
        order = np.lexsort((ev.imag, ev.real))
        ev, vec = ev[order], vec[:, order]
        names = [""] * ev.size
        rest = list(range(ev.size))
        if self.rider is not None:
            share = np.abs(vec[2]) / np.abs(vec[:3]).sum(axis=0)
            k = int(np.argmax(share))
            mate = [j for j in rest if j != k and abs(ev[j] - np.conj(ev[k])) < 1e-9
                    and abs(ev[k].imag) > 1e-9]
            for j in [k, *mate]:
                names[j] = "rider"
                rest.remove(j)
        if len(rest) == 4:
            labels = label_modes(ev[rest])[0]
            for name, value in labels.items():
                for j in rest:
                    if not names[j] and (ev[j] == value or (name == "weave" and ev[j] ==
                                                            np.conj(value))):
                        names[j] = name.removesuffix("_2")
        return [n or "mode" for n in names]

    def _weave_real(self, v: float) -> float:
        ev = np.linalg.eigvals(self.state_matrix(v))
        cplx = ev[np.abs(ev.imag) > 1e-9]
        return float(cplx.real.max()) if cplx.size else math.nan

    def _capsize_real(self, v: float) -> float:
        ev = np.linalg.eigvals(self.state_matrix(v))
        real = ev[np.abs(ev.imag) <= 1e-9].real
        return float(real.max()) if real.size else math.nan

    def _grid_reals(self, grid: np.ndarray, oscillating: bool) -> np.ndarray:
        """:meth:`_weave_real` (``oscillating``) or :meth:`_capsize_real` at every grid speed.

        One batched eigenvalue call (numpy's per-speed loop was most of the speeds' cost).
        """
        ev = np.linalg.eigvals(self.state_matrix(grid))
        keep = (np.abs(ev.imag) > 1e-9) if oscillating else (np.abs(ev.imag) <= 1e-9)
        real = np.where(keep, ev.real, -np.inf).max(axis=-1)
        return np.where(keep.any(axis=-1), real, np.nan)

    def _crossing(self, fun, grid: np.ndarray, falling: bool,
                  vals: np.ndarray | None = None) -> float:
        from scipy.optimize import brentq  # a quarter second to import: only when needed

        if vals is None:
            vals = np.array([fun(v) for v in grid])
        for k in range(len(grid) - 1):
            a, b = vals[k], vals[k + 1]
            if np.isfinite(a) and np.isfinite(b) and (a > 0 >= b if falling else a < 0 <= b):
                return float(brentq(fun, grid[k], grid[k + 1], xtol=1e-15, rtol=1e-15,
                                    maxiter=200))
        return math.nan

    def _max_real(self, v: float) -> float:
        return float(np.linalg.eigvals(self.state_matrix(v)).real.max())

    @cached_property
    def weave_speed(self) -> float:
        """Speed (m/s) above which the weave mode is stable (NaN if none in 0.01–50 m/s).

        With a leaning rider, the lower end of the self-stable range (:attr:`stable_speed_range`,
        every mode, the rider's included).
        """
        if self.rider is not None:
            return self.stable_speed_range[0]
        grid = np.linspace(0.01, 50, 2000)
        return self._crossing(self._weave_real, grid, falling=True,
                              vals=self._grid_reals(grid, oscillating=True))

    @cached_property
    def capsize_speed(self) -> float:
        """Speed (m/s) above which the capsize mode is unstable (NaN if none).

        With a leaning rider, the upper end of the self-stable range.
        """
        if self.rider is not None:
            return self.stable_speed_range[1]
        start = self.weave_speed if math.isfinite(self.weave_speed) else 0.01
        grid = np.linspace(start, 50, 2000)
        return self._crossing(self._capsize_real, grid, falling=False,
                              vals=self._grid_reals(grid, oscillating=False))

    @cached_property
    def stable_speed_range(self) -> tuple[float, float]:
        """(lowest, highest) speed (m/s) of the self-stable range.

        Every eigenvalue's real part is negative in between; NaN where there is none in 0.01–50
        m/s. For the bicycle alone it is (weave speed, capsize speed); with a leaning rider the
        first speed from which every mode is stable and the next from which one is not.
        """
        if self.rider is None:
            return self.weave_speed, self.capsize_speed
        grid = np.linspace(0.01, 50, 2000)
        vals = np.linalg.eigvals(self.state_matrix(grid)).real.max(axis=-1)  # batched
        low = self._crossing(self._max_real, grid, falling=True, vals=vals)
        if not math.isfinite(low):
            return math.nan, math.nan
        above = grid > low
        rest = np.concatenate([[low + 1e-9], grid[above]])
        return low, self._crossing(self._max_real, rest, falling=False,
                                   vals=np.concatenate([[self._max_real(low + 1e-9)],
                                                        vals[above]]))


def eigenvalues(p: BenchmarkParameters, v: np.ndarray | float) -> np.ndarray:
    """Eigenvalues (1/s) of the benchmark bicycle at speeds v (m/s), shape (..., 4)."""
    return LinearWhipple(p).eigenvalues(v)


def label_modes(ev: np.ndarray) -> list[dict[str, complex]]:
    """Name the modes of each row of eigenvalues (sorted as :meth:`LinearWhipple.eigenvalues`).

    Where a complex pair exists it is the weave; of the two real eigenvalues the most negative is
    castering and the other capsize. Where all four are real (low speed) the most negative is
    castering, the largest is the inverted-pendulum-like capsize, and the middle two are the
    real-valued weave.
    """
    rows = np.atleast_2d(ev)
    out = []
    for row in rows:
        cplx = row[np.abs(row.imag) > 1e-9]
        real = np.sort(row[np.abs(row.imag) <= 1e-9].real)
        if cplx.size == 2:
            out.append({"weave": complex(cplx[np.argmax(cplx.imag)]),
                        "castering": complex(real[0]), "capsize": complex(real[-1])})
        elif real.size == 4:
            out.append({"castering": complex(real[0]), "weave": complex(real[2]),
                        "weave_2": complex(real[1]), "capsize": complex(real[3])})
        else:
            out.append({f"mode_{i}": complex(x) for i, x in enumerate(row)})
    return out
