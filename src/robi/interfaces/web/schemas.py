"""Request bodies of the web API (pydantic): what a run, a check or a sweep may ask for.

The limits keep any one request from exhausting the server: simulated time, output points,
tolerances, steps, text lengths. Every bad value is answered 422 with its field's location.
"""

from __future__ import annotations

import math
import os
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator, model_validator

from robi.bicycle.description import Bicycle, _lists_to_tuples
from robi.inputs import ACTUATORS, InputError, compile_inputs
from robi.models import entry, kinds

__all__ = ["LIMITS", "BicycleBody", "ControllerSpec", "DesignRequest", "Initial", "RunRequest",
           "Solver", "StabilityRequest", "TomlBody", "Torques"]

#: request limits (SI units)
LIMITS = {"t_end_s": 120.0, "output_points": 100_000, "max_steps": 2_000_000,
          "run_wall_s": 60.0, "queued_runs": 200, "body_bytes": 1_000_000,
          "stability_points": 2_000, "stability_points_controlled": 400,
          "toml_chars": 200_000, "cache_runs": 32, "cache_bytes": 256 * 2**20,
          "analyses_at_once": max(2, min(8, os.cpu_count() or 2)),
          "answers_at_once": max(2, min(8, os.cpu_count() or 2)), "waiters": 1000}

STRICT = ConfigDict(extra="forbid")


def _no_server_files(data: Any) -> Any:
    """Refuse a rider that names files (Yeadon): the web app reads no files of the server."""
    if isinstance(data, dict):
        rider = data.get("rider")
        if isinstance(rider, dict):
            for key in ("yeadon_measurements", "yeadon_configuration"):
                if rider.get(key) is not None:
                    raise ValueError(f"rider.{key}: the web app reads no files on the server; "
                                     "allowed: a cuboid rider (mass, size, position)")
    return data


class WebBicycle(Bicycle):
    """A bicycle description as the web app takes it (JSON; no server files)."""

    @model_validator(mode="before")
    @classmethod
    def _files(cls, data: Any) -> Any:
        # JSON arrays as tuples, as for TOML: the strict model takes fixed-size tuples only
        return _lists_to_tuples(_no_server_files(data))


class BicycleBody(BaseModel):
    """A bicycle to check or convert."""

    model_config = STRICT
    bicycle: WebBicycle


class TomlBody(BaseModel):
    """A bicycle file's text."""

    model_config = STRICT
    toml: str = Field(max_length=LIMITS["toml_chars"])


class Initial(BaseModel):
    """The start (rad, rad/s).

    Its forward speed is ``speed`` (m/s), or ω0·R when only ``omega0`` (rad/s, ROBI's front-wheel
    rate) is given.
    """

    model_config = STRICT
    lean0: float = Field(0.0, ge=-1.4, le=1.4, description="lean (rad)")
    steer0: float = Field(0.0, ge=-1.4, le=1.4, description="steer (rad)")
    lean_rate0: float = Field(0.0, ge=-100.0, le=100.0, description="lean rate (rad/s)")
    steer_rate0: float = Field(0.0, ge=-100.0, le=100.0, description="steer rate (rad/s)")
    rider_lean0: float = Field(0.0, ge=-1.4, le=1.4,
                               description="a leaning rider's lean, upper body to frame (rad); "
                                           "ROBI with rider.hinge only")
    omega0: float = Field(40.0, ge=-1000.0, le=1000.0,
                          description="front-wheel rate (rad/s); the speed is ω0·R unless "
                                      "speed is given")
    speed: float = Field(5.0, ge=-50.0, le=50.0, description="forward speed (m/s)")


class Torques(BaseModel):
    """Torque inputs per joint, in the library's text form (numbers, kinds, expressions)."""

    model_config = STRICT
    lean: str = Field("0", max_length=500, description="lean (roll) torque (N m)")
    steer: str = Field("0", max_length=500, description="steer torque (N m)")
    wheel: str = Field("0", max_length=500,
                       description="wheel torque (N m): ROBI front wheel, Whipple rear drive")
    rider_lean: str = Field("0", max_length=500,
                            description="a leaning rider's hip torque (N m), upper body to "
                                        "frame; ROBI with rider.hinge only")

    @field_validator("lean", "steer", "wheel")
    @classmethod
    def _compiles(cls, value: str, info) -> str:
        try:
            compile_inputs({info.field_name: _text(value)})
        except InputError as exc:
            raise ValueError(str(exc).removeprefix(f"torques.{info.field_name}: ")) from None
        return value

    @field_validator("rider_lean")
    @classmethod
    def _compiles_for_a_rider(cls, value: str) -> str:
        try:
            compile_inputs({"rider_lean": _text(value)}, names=(*ACTUATORS, "rider_lean"))
        except InputError as exc:
            raise ValueError(str(exc).removeprefix("torques.rider_lean: ")) from None
        return value

    def as_inputs(self, actuators: tuple[str, ...] = ACTUATORS) -> dict[str, str | float]:
        """The inputs for :func:`robi.simulate`, one per actuator of the model."""
        return {k: _text(getattr(self, k)) for k in actuators}

    @property
    def leans(self) -> bool:
        """Whether a rider's lean torque is asked for."""
        return _text(self.rider_lean) != 0.0


def _text(value: str) -> str | float:
    try:
        number = float(value)
    except ValueError:
        return value
    return number if math.isfinite(number) else value


class Solver(BaseModel):
    """Integration settings."""

    model_config = STRICT
    method: Literal["RK45", "RK23", "DOP853"] = "DOP853"
    rtol: float = Field(1e-8, ge=1e-13, le=0.1)
    atol: float = Field(1e-9, ge=1e-14, le=1.0)
    t_end: float = Field(10.0, gt=0.0, le=LIMITS["t_end_s"], description="s")
    output_dt: float = Field(0.01, ge=1e-4, le=1.0, description="s")
    fall_angle: float = Field(math.pi / 2, gt=0.0, le=math.pi,
                              description="rad (Whipple: at most 1.5)")
    steer_limit: float | None = Field(None, gt=0.0, le=1.5, description="rad: the run ends "
                                      "when |steer| reaches it (models with a steer limit; "
                                      "default the model's)")

    @model_validator(mode="after")
    def _points(self) -> Solver:
        if self.output_dt > self.t_end:
            raise ValueError(f"output_dt = {self.output_dt} s: longer than t_end = "
                             f"{self.t_end} s; allowed: at most t_end")
        n = self.t_end / self.output_dt
        limit = LIMITS["output_points"]
        if n > limit * (1 + 1e-9):  # 10 s every 1e-4 s is 100,000 intervals, not 100,000.0…1
            raise ValueError(f"output_dt = {self.output_dt} s: t_end / output_dt = {n:,.1f} "
                             f"output intervals; allowed: at most {limit:,}")
        return self


class ControllerSpec(BaseModel):
    """A controller for the run (:mod:`robi.control`); its torques add to the inputs."""

    model_config = STRICT
    kind: Literal["none", "lqr", "scheduled", "pid"] = "none"
    design_speed: float | None = Field(None, gt=0.0, le=50.0,
                                       description="LQR design speed (m/s); default: the run's")
    kp: float = Field(0.0, ge=-1e6, le=1e6, description="PID: N m/rad")
    kd: float = Field(0.0, ge=-1e6, le=1e6, description="PID: N m s/rad")
    ki: float = Field(0.0, ge=-1e6, le=1e6, description="PID: N m/(rad s)")
    actuator: Literal["lean", "steer", "wheel", "rider_lean"] = "steer"
    actuators: tuple[Literal["lean", "steer", "rider_lean"], ...] | None = Field(
        None, min_length=1, max_length=3, description="LQR: the torques it uses (default the "
        "model's; rider_lean alone: hands-free, for a leaning rider)")
    limits: tuple[float, float, float] | tuple[float, float, float, float] | None = Field(
        None, description="saturation per actuator (lean, steer, wheel[, rider_lean]), N m")
    speed_hold: float | None = Field(None, ge=-50.0, le=50.0,
                                     description="hold this speed (m/s) with the wheel torque")
    period: float = Field(0.002, ge=1e-4, le=0.1, description="sampling period (s)")
    noise: tuple[float, float, float, float, float] | None = Field(
        None, description="sensor noise, standard deviations of lean, steer (rad), their rates "
        "(rad/s) and speed (m/s)")

    @property
    def leans(self) -> bool:
        """Whether it asks for a leaning rider's torque or limit."""
        return (self.actuator == "rider_lean" or "rider_lean" in (self.actuators or ())
                or (self.limits is not None and len(self.limits) == 4))
    delay: int = Field(0, ge=0, le=1000, description="sensor delay (sampling periods)")
    seed: int = Field(0, ge=0, le=2**31 - 1, description="noise seed")

    @field_validator("noise")
    @classmethod
    def _noise(cls, v):
        if v is not None and not all(x >= 0 and math.isfinite(x) for x in v):
            raise ValueError("noise: allowed: five standard deviations ≥ 0")
        return v

    @field_validator("actuators")
    @classmethod
    def _distinct(cls, v):
        if v is not None and len(set(v)) != len(v):
            raise ValueError(f"actuators = {list(v)}: allowed: distinct ones of lean, steer, "
                             "rider_lean")
        return v

    @field_validator("limits")
    @classmethod
    def _positive(cls, v):
        if v is not None and not all(x > 0 and math.isfinite(x) for x in v):
            raise ValueError("limits: allowed: three torques > 0 N m (four with a leaning "
                             "rider's)")
        return v


def _registered(kind: str) -> str:
    if kind not in kinds():
        raise ValueError(f"model = {kind!r}: allowed: {', '.join(kinds())}")
    return kind


#: a registered model's name (robi.models)
ModelKind = Annotated[str, Field(max_length=32, description="a model of robi.models: "
                                 "robi, whipple, …"), AfterValidator(_registered)]


class RunRequest(BaseModel):
    """One simulation: a bicycle, a model, a start, torque inputs and solver settings."""

    model_config = STRICT
    name: str = Field("", max_length=120)
    model: ModelKind = "robi"
    bicycle: WebBicycle
    initial: Initial = Initial()
    torques: Torques = Torques()
    solver: Solver = Solver()
    controller: ControllerSpec = ControllerSpec()

    @field_validator("name")
    @classmethod
    def _printable(cls, v: str) -> str:
        if not v.isprintable():
            raise ValueError("name: allowed: printable text")
        return v

    @model_validator(mode="after")
    def _a_rider_to_lean(self) -> RunRequest:
        hinged = self.bicycle.has_rider_hinge
        if not hinged and (self.torques.leans or self.initial.rider_lean0 != 0.0):
            raise ValueError("torques.rider_lean, initial.rider_lean0: allowed: 0 unless the "
                             "rider leans (a rider with rider.hinge)")
        _controller_fits(self.bicycle, self.controller)
        if self.solver.steer_limit is not None and entry(self.model).steer_limit is None:
            raise ValueError(f"solver.steer_limit: the {self.model} model has no steer limit; "
                             "allowed: leave it out")
        return self


def _controller_fits(bicycle: WebBicycle, controller: ControllerSpec) -> None:
    """Refuse a controller on a rider's lean where nobody leans (at validation: 422)."""
    if (not bicycle.has_rider_hinge and controller.kind != "none" and controller.leans):
        raise ValueError("controller: rider_lean (actuator, actuators or a fourth limit): "
                         "allowed only where the rider leans (a rider with rider.hinge)")


class DesignRequest(BaseModel):
    """Design a controller at a speed: gains and closed-loop eigenvalues."""

    model_config = STRICT
    bicycle: WebBicycle
    model: ModelKind = "robi"
    controller: ControllerSpec = ControllerSpec(kind="lqr")
    speed: float = Field(3.0, gt=0.0, le=50.0, description="m/s")
    attraction: bool = Field(True, description="also find the region of attraction along lean "
                             "on the nonlinear model (a few short runs)")

    @model_validator(mode="after")
    def _a_rider_to_lean(self) -> DesignRequest:
        _controller_fits(self.bicycle, self.controller)
        return self


class TurnRequest(BaseModel):
    """A steady turn: a bicycle, a rolling model, a speed and a lean or a radius."""

    model_config = STRICT
    bicycle: WebBicycle
    model: ModelKind = "whipple"
    speed: float = Field(5.0, gt=0.0, le=100.0, description="forward speed of the rear "
                         "contact (m/s)")
    lean: float | None = Field(0.2, ge=-1.4, le=1.4, description="lean of the rear frame "
                               "(rad, positive right); or give radius")
    radius: float | None = Field(None, ge=-1e6, le=1e6, description="or the rear contact's "
                                 "radius (m, positive turning right, |radius| ≥ 0.5)")
    rider_lean: float | None = Field(None, ge=-1.2, le=1.2, description="a leaning rider's "
                                     "lean on the frame (rad), hip-held; none: passive")

    @model_validator(mode="after")
    def _one_way(self) -> TurnRequest:
        if (self.lean is None) == (self.radius is None):
            raise ValueError("lean, radius: allowed: exactly one of them (rad, or m)")
        if self.radius is not None and abs(self.radius) < 0.5:
            raise ValueError(f"radius = {self.radius!r}: allowed: |radius| ≥ 0.5 m")
        if self.rider_lean is not None and not self.bicycle.has_rider_hinge:
            raise ValueError("rider_lean: allowed only where the rider leans (a rider with "
                             "rider.hinge)")
        return self


class TurnMapRequest(BaseModel):
    """A steer-torque map: a bicycle, a rolling model, speeds (m/s) and leans (rad), a rider.

    Bounded: at most 100 speeds × 12 leans.
    """

    model_config = STRICT
    bicycle: WebBicycle
    model: ModelKind = "whipple"
    speed_min: float = Field(1.0, ge=0.1, le=30.0, description="lowest speed (m/s)")
    speed_max: float = Field(10.0, ge=0.2, le=30.0, description="highest speed (m/s)")
    speeds: int = Field(46, ge=2, le=100, description="speeds, evenly spread")
    leans: tuple[float, ...] = Field((0.05, 0.1, 0.2, 0.3), min_length=1, max_length=12,
                                     description="leans of the rear frame (rad, each "
                                     "within ±1.4)")
    into_turn: float | None = Field(None, ge=-1.0, le=1.0, description="a leaning rider "
                                    "held leaning into each turn (rad; negative: out of it); "
                                    "none: passive")

    @model_validator(mode="after")
    def _a_grid(self) -> TurnMapRequest:
        if self.speed_max <= self.speed_min:
            raise ValueError(f"speed_max = {self.speed_max!r}: allowed: above speed_min = "
                             f"{self.speed_min!r} m/s")
        bad = [v for v in self.leans if not (math.isfinite(v) and abs(v) <= 1.4)]
        if bad:
            raise ValueError(f"leans: {bad[0]!r}: allowed: leans within ±1.4 rad")
        if self.into_turn is not None and not self.bicycle.has_rider_hinge:
            raise ValueError("into_turn: allowed only where the rider leans (a rider with "
                             "rider.hinge)")
        return self


class CourseRequest(BaseModel):
    """A course ridden: a bicycle, a rolling model, a course (preset or file), a speed, a rider.

    The run is bounded: at most ``t_end_s`` of simulated time (the course's length at the speed
    plus 20 %, or less).
    """

    model_config = STRICT
    bicycle: WebBicycle
    model: ModelKind = "whipple"
    course: str = Field("lane-change", max_length=80, description="a preset: lane-change, "
                        "slalom, circle, figure-eight")
    course_toml: str | None = Field(None, max_length=LIMITS["toml_chars"],
                                    description="or a course file (TOML text)")
    speed: float = Field(5.0, ge=0.5, le=30.0, description="speed held (m/s)")
    actuators: tuple[Literal["steer", "rider_lean"], ...] = Field(
        ("steer",), min_length=1, max_length=2, description="the controller's torques")
    max_points: int = Field(2000, ge=2, le=20_000, description="samples of the track sent")
    max_frames: int = Field(0, ge=0, le=4000, description="frames of the 3D motion sent "
                            "(0: none)")

    @model_validator(mode="after")
    def _a_rider_to_lean(self) -> CourseRequest:
        if "rider_lean" in self.actuators and not self.bicycle.has_rider_hinge:
            raise ValueError("actuators: rider_lean: allowed only where the rider leans (a "
                             "rider with rider.hinge)")
        return self


class OptimalRequest(BaseModel):
    """An optimal manoeuvre: a bicycle, a model that has the equations, the manoeuvre, a rider.

    The reference lane change (``offset`` m in ``duration`` s, no drive torque) or a course
    (a preset or a file) within its corridor (the drive torque free). Bounded: at most 201
    nodes, 300 IPOPT iterations and 120 s of solving.
    """

    model_config = STRICT
    bicycle: WebBicycle
    model: ModelKind = "whipple"
    manoeuvre: Literal["lane-change", "course"] = "lane-change"
    course: str = Field("lane-change", max_length=80, description="with manoeuvre course: a "
                        "preset (lane-change, slalom, circle, figure-eight)")
    course_toml: str | None = Field(None, max_length=LIMITS["toml_chars"],
                                    description="or a course file (TOML text)")
    speed: float = Field(5.0, ge=0.5, le=15.0, description="speed at the start (m/s)")
    offset: float = Field(3.0, ge=-10.0, le=10.0, description="the lane change's offset "
                          "(m, positive right)")
    duration: float = Field(4.0, ge=1.0, le=30.0, description="the lane change's duration (s)")
    actuators: tuple[Literal["steer", "rider_lean"], ...] = Field(
        ("steer",), min_length=1, max_length=2, description="the torques free to use")
    nodes: int | None = Field(None, ge=11, le=201, description="collocation nodes (default: "
                              "61 for the lane change, one every 0.2 s on a course)")
    max_frames: int = Field(600, ge=0, le=2000, description="frames of the 3D motion sent")

    @model_validator(mode="after")
    def _a_rider_to_lean(self) -> OptimalRequest:
        if "rider_lean" in self.actuators and not self.bicycle.has_rider_hinge:
            raise ValueError("actuators: rider_lean: allowed only where the rider leans (a "
                             "rider with rider.hinge)")
        if len(set(self.actuators)) != len(self.actuators):
            raise ValueError(f"actuators = {list(self.actuators)}: allowed: distinct ones")
        return self


class HandsFreeRequest(BaseModel):
    """The hands-free circles of a bicycle: a rolling model, how far to follow them."""

    model_config = STRICT
    bicycle: WebBicycle
    model: ModelKind = "whipple"
    lean_max: float = Field(0.6, ge=0.01, le=1.3, description="largest lean followed (rad)")
    step: float = Field(0.01, ge=1e-3, le=0.1, description="arclength step")
    max_points: int = Field(1000, ge=2, le=LIMITS["stability_points"] * 4,
                            description="most points")


class StabilityRequest(BaseModel):
    """Eigenvalues against speed for one bicycle (ROBI and the linear Whipple model)."""

    model_config = STRICT
    bicycle: WebBicycle
    speed_max: float = Field(10.0, gt=0.0, le=100.0, description="highest speed (m/s)")
    points: int = Field(200, ge=2, le=LIMITS["stability_points"],
                        description="speeds (with a controller: at most "
                        f"{LIMITS['stability_points_controlled']}, each a design)")
    controller: ControllerSpec = ControllerSpec()
    model: ModelKind = "robi"  # the model the controller's closed loop is computed for

    @model_validator(mode="after")
    def _work(self) -> StabilityRequest:
        most = LIMITS["stability_points_controlled"]
        if self.controller.kind != "none" and self.points > most:
            raise ValueError(f"points = {self.points}: with a controller each speed is a "
                             f"design; allowed: at most {most}")
        return self
