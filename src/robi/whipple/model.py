"""The nonlinear Whipple bicycle as a model of the model interface (:mod:`robi.protocol`)."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from robi.bicycle import Bicycle, BicycleError
from robi.bicycle.rider import HIP_RANGE
from robi.inputs import ACTUATORS, InputProgram
from robi.integrate.checks import MESSAGES, finite
from robi.integrate.result import Run
from robi.whipple.convert import benchmark_from_bicycle
from robi.whipple.linear import BenchmarkParameters, LinearWhipple, UpperBodyParameters
from robi.whipple.nonlinear import WhippleBicycle
from robi.whipple.outputs import input_view, whipple_run

__all__ = ["WHIPPLE_MESSAGES", "WhippleModel"]

WHIPPLE_MESSAGES = {**MESSAGES,
                    1: "A termination event occurred: the bicycle fell (|lean| reached "
                       "fall_angle).",
                    2: "A termination event occurred: |steer| reached steer_limit.",
                    3: "A termination event occurred: |rider_lean| reached the hip's range "
                       "of motion."}
#: beyond this lean (rad) a knife-edge bicycle lies on the ground: fall angles are capped here
MAX_FALL_ANGLE = 1.5


class WhippleModel(WhippleBicycle):
    """The nonlinear Whipple bicycle with the model interface.

    A :class:`~robi.whipple.nonlinear.WhippleBicycle` from benchmark parameters, or
    (:meth:`from_bicycle`) from a bicycle description, which it then keeps (a rider can be moved).

    ``steer_limit`` (rad, in (0, 1.5]) ends a run when |steer| reaches it: near 92° (benchmark
    bicycle) Moore's independent speeds stop being independent, and no fork turns that far.
    ``hip_range`` (rad, in (0, π]) ends a leaning rider's run when its |rider_lean| reaches it
    (default: the bicycle's ``rider.hinge.range_of_motion``, else a human's 35°).
    """

    kind: ClassVar[str] = "whipple"
    title: ClassVar[str] = "the nonlinear Whipple bicycle (rolling, knife-edge wheels)"
    messages: ClassVar[dict[int, str]] = WHIPPLE_MESSAGES
    #: a rider balances a bicycle with steer torque alone
    lqr_defaults: ClassVar[dict] = {"actuators": ("steer",), "Q": (100.0, 10.0, 1.0, 1.0),
                                    "R": 0.01, "integral": 0.0}
    #: a fixed PD on lean through the steer torque: steer into the fall
    pid_defaults: ClassVar[dict] = {"kp": 40.0, "kd": 20.0, "actuator": "steer"}
    default_fall_angle: ClassVar[float] = 1.0

    def __init__(self, params: BenchmarkParameters | None = None,
                 bicycle: Bicycle | None = None, steer_limit: float = 1.4,
                 rider: UpperBodyParameters | None = None,
                 hip_range: float | None = None) -> None:
        try:
            super().__init__(params, rider)
        except ValueError as exc:  # the rear body less the upper body is not a body
            raise BicycleError(str(exc)) from None
        self.bicycle = bicycle
        self.steer_limit = finite("steer_limit", steer_limit, 0.0, 1.5, lo_open=True,
                                  unit=" rad")
        self._hip_range = None if hip_range is None else finite(
            "hip_range", hip_range, 0.0, math.pi, lo_open=True, unit=" rad")

    @property
    def bicycle_toml(self) -> str | None:
        """The bicycle as TOML text (stored in every result's metadata); None without one.

        Made once per description (a frozen one): a study's hundreds of short runs would
        otherwise spend 1-2 ms each writing the same text.
        """
        bike = self.bicycle
        if bike is None:
            return None
        made = self.__dict__.get("_toml")
        if made is None or made[0] is not bike:
            made = self._toml = (bike, bike.to_toml())
        return made[1]

    @classmethod
    def from_bicycle(cls, bicycle: Bicycle) -> WhippleModel:
        """Build the Whipple bicycle of a ROBI bicycle description.

        Through :func:`robi.whipple.convert.benchmark_from_bicycle`.
        """
        conv = benchmark_from_bicycle(bicycle)
        return cls(conv.parameters, bicycle=bicycle, rider=conv.rider)

    @property
    def state(self) -> tuple[str, ...]:
        """Names of the integrated state.

        Moore's coordinates but the pitch, then the speeds u4, u6, u7 (with a leaning rider its
        lean q9 and rate u9 too).
        """
        rider = self.n == 9
        return ("x_rear", "y_rear", "yaw", "lean", "rear_wheel_angle_q6", "steer",
                "front_wheel_angle_q8", *(("rider_lean",) if rider else ()), "lean_rate",
                "rear_wheel_rate_u6", "steer_rate", *(("rider_lean_rate",) if rider else ()))

    @property
    def state_units(self) -> tuple[str, ...]:
        """Units of :attr:`state`."""
        k = self.n - 5
        return ("m", "m") + ("rad",) * (k + 2) + ("rad/s",) * k

    @property
    def actuators(self) -> tuple[str, ...]:
        """lean, steer, wheel, and a leaning rider's ``rider_lean`` (the hip torque T9)."""
        return ACTUATORS + (("rider_lean",) if self.n == 9 else ())

    @property
    def sensors(self) -> tuple[np.ndarray, float]:
        """State indices of roll, steer, their rates and u6; speed per u6 (−r_R, m).

        With a leaning rider its q9 and u9 follow.
        """
        m = self.n - 1  # where the speeds start
        rider = [7, 11] if self.n == 9 else []
        return np.array([3, 5, m, m + 2, m + 1, *rider], dtype=np.int64), -self.params.rR

    def initial_state(self, speed: float, lean: float = 0.0, steer: float = 0.0,
                      lean_rate: float = 0.0, steer_rate: float = 0.0) -> np.ndarray:
        """Give the integrated state of a start at ``speed`` (m/s, rear contact).

        The pitch and the dependent speeds are solved; a leaning rider starts upright on the
        rear frame (q9 = u9 = 0).
        """
        q, u = self.upright(speed, lean, steer, lean_rate, steer_rate)
        keep = [0, 1, 2, 3, 5, 6, 7, 8][: self.n - 1]
        return np.concatenate([q[keep], u[[3, 5, 6, 8][: self.n - 5]]])

    def events(self, fall_angle: float) -> tuple[np.ndarray, np.ndarray]:
        """Give the terminal events: the fall, the steer limit and a leaning rider's hip range.

        |steer| reaching ``steer_limit``, a leaning rider's |rider_lean| reaching
        :attr:`hip_range`. The fall is |roll| reaching ``fall_angle`` (rad, in (0, π]),
        capped at 1.5 rad where the bicycle lies on the ground.
        """
        fall_angle = finite("fall_angle", fall_angle, 0.0, math.pi, lo_open=True, unit=" rad")
        limits, indices = [min(fall_angle, MAX_FALL_ANGLE), self.steer_limit], [3, 5]
        if self.n == 9:  # a leaning rider: its hip's range of motion too
            limits.append(self.hip_range)
            indices.append(self.state.index("rider_lean"))
        return np.array(limits), np.array(indices, dtype=np.int64)

    @property
    def hip_range(self) -> float:
        """Give a leaning rider's range of motion on the hip (rad).

        As given, else its bicycle's, else a human's (:data:`robi.bicycle.rider.HIP_RANGE`).
        """
        if self._hip_range is not None:
            return self._hip_range
        bike = self.bicycle
        if bike is not None and bike.has_rider_hinge:
            return bike.rider.hinge.range_of_motion
        return HIP_RANGE

    @property
    def event_words(self) -> tuple[str, ...]:
        """The terminal events' coordinates, in :meth:`events`' order (their end in words)."""
        return ("lean", "steer", "rider_lean") if self.n == 9 else ("lean", "steer")

    def input_view(self, Y: np.ndarray) -> np.ndarray:
        """(lean, steer, wheel[, rider_lean], rates) = (q4, q7, −q6[, q9], u4, u7, −u6[, u9])."""
        return input_view(Y)

    def mode_names(self, speed: float) -> list[str]:
        """Name the eigenvalues of :meth:`linearise` at ``speed`` (m/s), sorted by real part.

        Weave, castering, capsize, and a leaning rider's own mode (``rider``), as
        :meth:`robi.whipple.linear.LinearWhipple.mode_names`.
        """
        return self.linear.mode_names(speed)

    @property
    def notes(self) -> dict[str, str]:
        """What the conversion of the description made of it (empty without a description).

        How the rear wheel was found, and the largest off-mid-plane quantities the Whipple
        bicycle cannot hold (COM y, m; inertia products, kg m²), dropped.
        """
        if self.bicycle is None:
            return {}
        conv = benchmark_from_bicycle(self.bicycle)
        return {"rear wheel": conv.rear_wheel,
                "dropped off-mid-plane COM y": f"{conv.dropped['com_y']:.4f} m",
                "dropped inertia products": f"{conv.dropped['products']:.4f} kg m²"}

    @property
    def linear(self) -> LinearWhipple:
        """The linear benchmark model of these parameters (with the leaning rider's third row)."""
        return LinearWhipple(self.params, self.rider)

    def linearise(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Return (A, B) of the linear benchmark model (Meijaard et al. 2007) at ``speed`` (m/s).

        B's lean and steer columns are M⁻¹, its wheel column zero; with a leaning rider 6×6 and
        6×4 (x = lean, steer, rider lean and their rates; the rider's column M⁻¹ too).
        """
        lin = self.linear
        m = lin.n
        B = np.zeros((2 * m, m + 1))
        Minv = np.linalg.inv(lin.matrices[0])
        B[m:, :2] = Minv[:, :2]
        B[m:, 3:] = Minv[:, 2:]
        return lin.state_matrix(speed), B

    def outputs(self, T: np.ndarray, Y: np.ndarray, program: InputProgram, run: dict,
                torques: np.ndarray | None = None) -> Run:
        """Every output (:func:`robi.whipple.outputs.whipple_run`)."""
        return whipple_run(self, T, Y, program, run, torques)

    def with_bicycle(self, bicycle: Bicycle) -> WhippleModel:
        """Return the Whipple bicycle of another description."""
        conv = benchmark_from_bicycle(bicycle)
        return WhippleModel(conv.parameters, bicycle=bicycle, steer_limit=self.steer_limit,
                            rider=conv.rider, hip_range=self._hip_range)
