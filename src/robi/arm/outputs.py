"""ROBI's run outputs (spec §3).

The sampled states, the torques and, computed on first use, the accelerations, the joint terms D q̈,
c and h, and the link energies.
"""

from __future__ import annotations

import numpy as np

from robi._version import __version__
from robi.arm.kernels import terms_batch
from robi.inputs import ACTUATORS, InputProgram
from robi.integrate import rk
from robi.integrate.result import Run

__all__ = ["JOINTS", "LINKS", "RIDER_JOINT", "RIDER_LINK", "VARIABLES", "robi_run"]

#: ROBI's joints in chain order: the actuators themselves (lean, steer, wheel)
JOINTS = ACTUATORS
#: link names in chain order
LINKS = ("rear_part", "front_part", "front_wheel")
#: a leaning rider's joint (the hip hinge, the fourth) and link (the upper body)
RIDER_JOINT = "rider_lean"
RIDER_LINK = "upper_body"

#: name → (long_name, units)
VARIABLES = {
    "lean": ("lean angle χ (positive: leaning right)", "rad"),
    "steer": ("steer angle ψ (positive: front turns right)", "rad"),
    "wheel_angle": ("front-wheel rotation angle θ", "rad"),
    "lean_rate": ("lean rate dχ/dt", "rad/s"),
    "steer_rate": ("steer rate dψ/dt", "rad/s"),
    "wheel_rate": ("front-wheel angular velocity ω = dθ/dt", "rad/s"),
    "lean_acceleration": ("lean acceleration", "rad/s^2"),
    "steer_acceleration": ("steer acceleration", "rad/s^2"),
    "wheel_acceleration": ("front-wheel angular acceleration", "rad/s^2"),
    "rider_lean": ("rider lean φ, upper body to rear frame (positive: leaning right)", "rad"),
    "rider_lean_rate": ("rider lean rate dφ/dt", "rad/s"),
    "rider_lean_acceleration": ("rider lean acceleration", "rad/s^2"),
    "spring_energy": ("energy of the hip hinge's spring ½ k φ² (and the arms')", "J"),
    "arm_length_right": ("right arm's length, shoulder to grip", "m"),
    "arm_length_left": ("left arm's length, shoulder to grip", "m"),
    "speed": ("linear speed R·ω", "m/s"),
    "torque": ("applied joint torque τ (lean, steer, speed torque; rider lean)", "N m"),
    "inertial": ("inertial term Σ_k D_ik q̈_k per joint", "N m"),
    "gravity": ("gravity term c_i per joint", "N m"),
    "coriolis": ("Coriolis and centrifugal term h_i per joint", "N m"),
    "kinetic_energy": ("kinetic energy K_i per link", "J"),
    "potential_energy": ("potential energy P_i per link (above the ground)", "J"),
    "kinetic_energy_total": ("total kinetic energy", "J"),
    "potential_energy_total": ("total potential energy", "J"),
    "total_energy": ("total energy K + P (+ the hinge spring's)", "J"),
}


def _entries(data: dict) -> dict:
    return {k: ((dims,) if isinstance(dims, str) else dims, np.ascontiguousarray(v),
                {"long_name": VARIABLES[k][0], "units": VARIABLES[k][1]})
            for k, (dims, v) in data.items()}


def robi_run(model, T: np.ndarray, Y: np.ndarray, program: InputProgram, run: dict,
             torques: np.ndarray | None = None) -> Run:
    """Build every output of spec §3 of a :class:`~robi.arm.model.RobiModel` run.

    From sampled states Y = [q, q̇] at times T (s); the torques are the program's at each
    sample unless ``torques`` (N m, one row per sample) gives them.
    """
    m, n = T.shape[0], model.n
    if torques is None:
        torques = np.zeros((m, n))
        rk.torques_batch(T, Y, program.arrays, torques)
    tau = np.ascontiguousarray(torques, dtype=float)
    q, qd = Y[:, :n], Y[:, n:]
    springs = -model.stiffness * q - model.damping * qd  # the hip hinge's (N m)
    arm_lengths = None
    if model.has_arms:  # and the arms' (shoulders to grips)
        arm_tau, arm_lengths = model.arm_torques(Y)
        springs = springs + arm_tau

    def terms() -> dict:
        qdd, h, c = np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, n))
        K, P = np.zeros((m, n)), np.zeros((m, n))
        s = model.sign  # the kernels run on the DH chain's coordinates
        terms_batch(np.ascontiguousarray(Y * np.tile(s, 2)),
                    np.ascontiguousarray((tau + springs) * s), *model.kernel.args, qdd, h, c, K,
                    P)
        qdd, h, c = qdd * s, h * s, c * s
        spring = 0.5 * (model.stiffness * q * q).sum(1)
        if arm_lengths is not None:
            spring = spring + 0.5 * model.arms[0] * ((arm_lengths - model.arms[2]) ** 2).sum(1)
        out = {
            "lean_acceleration": ("time", qdd[:, 0]), "steer_acceleration": ("time", qdd[:, 1]),
            "wheel_acceleration": ("time", qdd[:, 2]),
            "inertial": (("time", "joint"), tau + springs - h - c),  # = D q̈
            "gravity": (("time", "joint"), c), "coriolis": (("time", "joint"), h),
            "kinetic_energy": (("time", "link"), K), "potential_energy": (("time", "link"), P),
            "kinetic_energy_total": ("time", K.sum(1)),
            "potential_energy_total": ("time", P.sum(1)),
            "total_energy": ("time", K.sum(1) + P.sum(1) + spring),
        }
        if n > 3:
            out["rider_lean_acceleration"] = ("time", qdd[:, 3])
            out["spring_energy"] = ("time", spring)
        if arm_lengths is not None:
            out["arm_length_right"] = ("time", arm_lengths[:, 0])
            out["arm_length_left"] = ("time", arm_lengths[:, 1])
        return _entries(out)

    variables = {
        "lean": ("time", q[:, 0]), "steer": ("time", q[:, 1]), "wheel_angle": ("time", q[:, 2]),
        "lean_rate": ("time", qd[:, 0]), "steer_rate": ("time", qd[:, 1]),
        "wheel_rate": ("time", qd[:, 2]), "speed": ("time", model.wheel_radius * qd[:, 2]),
        "torque": (("time", "actuator"), tau),
    }
    if n > 3:
        variables.update(rider_lean=("time", q[:, 3]), rider_lean_rate=("time", qd[:, 3]))
    variables = _entries(variables)
    coords = {
        "time": (("time",), T, {"long_name": "time", "units": "s"}),
        "joint": (("joint",), np.array(model.joints),
                  {"long_name": "joint (lean χ, steer ψ, wheel θ; rider lean φ)"}),
        "actuator": (("actuator",), np.array(model.actuators),
                     {"long_name": "actuator (lean, steer, wheel; rider lean)"}),
        "link": (("link",), np.array(model.links), {"long_name": "rigid link"}),
    }
    attrs = {
        "title": f"ROBI simulation of bicycle {model.bicycle.name!r}", "model": "robi",
        "bicycle_name": model.bicycle.name, "bicycle_toml": model.bicycle_toml,
        **{f"torque_{name}": text for name, text in zip(model.joints, program.descriptions,
                                                         strict=True)},
        "robi_version": __version__,
        "wheel_radius_m": model.wheel_radius, "units": "SI; angles in rad",
        **{k: (float(v) if isinstance(v, float) else v) for k, v in run.items()},
    }
    return Run(variables, coords, attrs, later=terms)
