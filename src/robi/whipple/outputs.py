"""The nonlinear Whipple bicycle's run outputs, in the one sign convention.

Contact paths, Moore's coordinates and rates with the wheels' turned to positive-forward, speed,
torques on the actuators (lean, steer, wheel; a positive wheel torque drives forward), energies and
the holonomic residual.
"""

from __future__ import annotations

import numpy as np

from robi._version import __version__
from robi.inputs import InputProgram
from robi.integrate import rk
from robi.integrate.result import Run
from robi.whipple.nonlinear import WhippleBicycle, arm_lengths_of, samples

__all__ = ["RIDER_TORQUES", "TORQUES", "VARIABLES", "input_view", "whipple_run"]

#: the torque dimension's labels, the actuators (robi.protocol.ACTUATORS): lean torque T4 (on
#: Moore's roll q4), steer torque T7, wheel torque −T6 (N m, positive speeds up), and a leaning
#: rider's hip torque T9
TORQUES = ("lean", "steer", "wheel")
RIDER_TORQUES = (*TORQUES, "rider_lean")

#: name → (long_name, units)
VARIABLES = {
    "x_rear": ("rear contact x (q1)", "m"), "y_rear": ("rear contact y (q2)", "m"),
    "x_front": ("front contact x", "m"), "y_front": ("front contact y", "m"),
    "yaw": ("yaw, heading of the rear frame (q3)", "rad"),
    "lean": ("lean φ of the rear frame, positive to the right (Moore's roll q4)", "rad"),
    "pitch": ("rear frame pitch (q5)", "rad"),
    "rear_wheel_angle": ("rear wheel angle, positive rolling forward (−q6)", "rad"),
    "steer": ("steer angle δ, positive to the right (q7)", "rad"),
    "front_wheel_angle": ("front wheel angle, positive rolling forward (−q8)", "rad"),
    "yaw_rate": ("yaw rate (u3)", "rad/s"), "lean_rate": ("lean rate (u4)", "rad/s"),
    "pitch_rate": ("pitch rate (u5)", "rad/s"),
    "rear_wheel_rate": ("rear wheel rate, positive rolling forward (−u6)", "rad/s"),
    "steer_rate": ("steer rate (u7)", "rad/s"),
    "wheel_rate": ("driven (rear) wheel rate, positive rolling forward (−u6)", "rad/s"),
    "front_wheel_rate": ("front wheel rate, positive rolling forward (−u8)", "rad/s"),
    "lean_acceleration": ("lean acceleration (u̇4)", "rad/s^2"),
    "steer_acceleration": ("steer acceleration (u̇7)", "rad/s^2"),
    "speed": ("forward speed of the rear contact", "m/s"),
    "torque": ("input torque on the actuators (lean T4, steer T7, wheel −T6: positive speeds "
               "up)", "N m"),
    "kinetic_energy": ("kinetic energy", "J"),
    "potential_energy": ("gravitational potential energy (zero: mass centres on the ground)",
                         "J"),
    "total_energy": ("kinetic + potential energy", "J"),
    "pitch_residual": ("front contact height above the ground (holonomic residual)", "m"),
    "rider_lean": ("rider lean, upper body to rear frame, positive to the right (q9)", "rad"),
    "rider_lean_rate": ("rider lean rate (u9)", "rad/s"),
    "rider_lean_acceleration": ("rider lean acceleration (u̇9)", "rad/s^2"),
    "spring_energy": ("energy of the hip hinge's spring ½ k q9² (and the arms')", "J"),
    "arm_length_right": ("right arm's length, shoulder to grip", "m"),
    "arm_length_left": ("left arm's length, shoulder to grip", "m"),
    "x_upper_body": ("upper body's mass centre x", "m"),
    "y_upper_body": ("upper body's mass centre y", "m"),
    "z_upper_body": ("upper body's mass centre z (down)", "m"),
}


def input_view(Y: np.ndarray) -> np.ndarray:
    """Give the torque inputs' view of integrator states Y.

    The view is (lean, steer, wheel) = (q4, q7, −q6) and their rates (u4, u7, −u6), as
    :func:`robi.whipple.nonlinear.whipple_rhs_into` builds it; with a leaning rider (12 state
    entries) (lean, steer, wheel, rider_lean) = (q4, q7, −q6, q9) and their rates.
    """
    k = 4 if Y.shape[1] == 12 else 3
    out = np.zeros((Y.shape[0], 2 * k))
    out[:, 0], out[:, 1], out[:, 2] = Y[:, 3], Y[:, 5], -Y[:, 4]
    s = Y.shape[1] - k  # the first speed, u4
    out[:, k], out[:, k + 1], out[:, k + 2] = Y[:, s], Y[:, s + 2], -Y[:, s + 1]
    if k == 4:
        out[:, 3], out[:, 7] = Y[:, 7], Y[:, 11]
    return out


def whipple_run(model: WhippleBicycle, T: np.ndarray, Y: np.ndarray, program: InputProgram,
                run: dict, torques: np.ndarray | None = None) -> Run:
    """Build every output of a Whipple run over ``time``.

    From sampled integrator states Y (see :data:`robi.whipple.nonlinear.STATE`) at times T (s);
    torques on the actuators (lean, steer, wheel; N m) from the program unless ``torques`` gives
    them per sample.
    """
    m, n = T.shape[0], model.n
    rider = n == 9
    if torques is None:
        torques = np.zeros((m, n - 5))
        rk.torques_batch(T, input_view(Y), program.arrays, torques)
    tau = np.ascontiguousarray(torques, dtype=float)
    kernel_T = np.zeros((m, 4))
    kernel_T[:, 0], kernel_T[:, 1], kernel_T[:, 2] = tau[:, 0], -tau[:, 2], tau[:, 1]
    if rider:  # the hip torque on the upper body: the input, the spring and the damper
        kernel_T[:, 3] = tau[:, 3] - model.rider.k * Y[:, 7] - model.rider.c * Y[:, 11]
    q, u, ud = np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, n))
    energy, points = np.zeros((m, 3)), np.zeros((m, 6, 3))
    samples(Y, kernel_T, model.P, model.nominal_pitch, q, u, ud, energy, points)
    spring = 0.5 * model.rider.k * q[:, 8] ** 2 if rider else 0.0
    arms = rider and model.rider.arms is not None
    if arms:  # the arms' springs, from the kernel's shoulder and grip points
        lengths = np.array([arm_lengths_of(q[k], model.P) for k in range(m)]).reshape(m, 2)
        spring = spring + 0.5 * model.rider.arms.k * (
            (lengths - model.rider.arms.rest_length) ** 2).sum(1)
    data = {
        "x_rear": q[:, 0], "y_rear": q[:, 1], "x_front": points[:, 0, 0],
        "y_front": points[:, 0, 1], "yaw": q[:, 2], "lean": q[:, 3], "pitch": q[:, 4],
        "rear_wheel_angle": -q[:, 5], "steer": q[:, 6], "front_wheel_angle": -q[:, 7],
        "yaw_rate": u[:, 2], "lean_rate": u[:, 3], "pitch_rate": u[:, 4],
        "rear_wheel_rate": -u[:, 5], "steer_rate": u[:, 6], "front_wheel_rate": -u[:, 7],
        "wheel_rate": -u[:, 5],
        "lean_acceleration": ud[:, 3], "steer_acceleration": ud[:, 6],
        "speed": u[:, 0] * np.cos(q[:, 2]) + u[:, 1] * np.sin(q[:, 2]),
        "kinetic_energy": energy[:, 0], "potential_energy": energy[:, 1],
        "total_energy": energy[:, 0] + energy[:, 1] + spring, "pitch_residual": -energy[:, 2],
    }
    if rider:
        data.update(rider_lean=q[:, 8], rider_lean_rate=u[:, 8], rider_lean_acceleration=ud[:, 8],
                    spring_energy=spring, x_upper_body=points[:, 5, 0],
                    y_upper_body=points[:, 5, 1], z_upper_body=points[:, 5, 2])
        if arms:
            data.update(arm_length_right=lengths[:, 0], arm_length_left=lengths[:, 1])
    variables = {k: (("time",), np.ascontiguousarray(v),
                     {"long_name": VARIABLES[k][0], "units": VARIABLES[k][1]})
                 for k, v in data.items()}
    variables["torque"] = (("time", "actuator"), tau,
                           {"long_name": VARIABLES["torque"][0] + (
                               "; rider_lean T9 on the upper body" if rider else ""),
                            "units": "N m"})
    coords = {"time": (("time",), T, {"long_name": "time", "units": "s"}),
              "actuator": (("actuator",), np.array(RIDER_TORQUES if rider else TORQUES),
                           {"long_name": "actuator (lean, steer, wheel; rider lean)"})}
    attrs = {"title": "nonlinear Whipple bicycle (Moore's coordinates)", "model": "whipple",
             "benchmark_parameters": model.params.model_dump_json(),
             "torque_lean": program.descriptions[0], "torque_steer": program.descriptions[1],
             "torque_wheel": program.descriptions[2], "robi_version": __version__,
             **({"torque_rider_lean": program.descriptions[3],
                 "rider_hinge": model.rider.model_dump_json()} if rider else {}),
             "units": "SI; angles in rad; ground axes x forward, y right, z down",
             **{k: (float(v) if isinstance(v, float) else v) for k, v in run.items()}}
    if hasattr(model, "steer_limit"):
        attrs["steer_limit"] = model.steer_limit
    bicycle = getattr(model, "bicycle", None)
    if bicycle is not None:  # every model's file names its bicycle
        toml = getattr(model, "bicycle_toml", None)
        attrs["bicycle_name"], attrs["bicycle_toml"] = bicycle.name, toml or bicycle.to_toml()
    return Run(variables, coords, attrs)
