"""The web API's answers, as pydantic models: what ``/openapi.json`` says each route sends.

The routes that answer plain JSON declare them as their ``response_model`` (FastAPI checks
every answer against it, and sends what it declares); those that write their JSON themselves
(a run's data and 3D motion, large arrays) name them in ``responses``, and the tests check
their answers. The front end's
types (``web/src/api.ts``) are checked against these schemas field by field
(``tests/interfaces/test_api_types.py``), so the two are not written apart.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["CourseInfo", "CourseRide", "Design", "Eigenvalues", "HandsFree", "Link",
           "ModelInfo", "ModelStart", "Packed", "Properties", "RunData", "RunRow", "Scene",
           "Stability", "StabilityModel", "StabilityRange", "Turn", "Variable"]

#: a number the server could not make finite (NaN, ±inf) is sent as null
Number = float | None


class _Answer(BaseModel):
    # an answer is what its model says: a key the route computes beyond it is not sent (the
    # front end's types are these, so it could not read it)
    model_config = ConfigDict(populate_by_name=True)


class ModelStart(_Answer):
    """A model's start field: its name, unit, label and default."""

    name: str
    units: Literal["m/s", "rad/s"]
    label: str
    default: float


class ModelInfo(_Answer):
    """A registered model (:mod:`robi.models`), as ``GET /api/models`` lists it."""

    kind: str
    title: str
    description: str
    start: ModelStart
    capabilities: list[str]
    figure: str
    scene: bool
    run_defaults: dict[str, Any]
    steer_limit: float | None = Field(None, description="its default steer limit (rad); "
                                      "None: none")


class Link(_Answer):
    """A link's mass (kg), centre of mass (m, own DH frame and design frame), inertia (kg m²)."""

    name: str
    mass: float
    com: list[float]
    com_design: list[float]
    inertia: list[list[float]]


class Properties(_Answer):
    """A bicycle's links, parts, 3D scene at rest and the arms' ties, with the units."""

    name: str
    links: list[Link]
    parts: list[dict[str, Any]]
    total_mass: float
    rider_mass: float | None
    scene: list[dict[str, Any]]
    ties: list[dict[str, Any]]
    trail: float = Field(description="trail c (m), from the wheel radius, tilt and fork offset")
    head_angle: float = Field(description="head angle π/2 − α (rad)")
    links_only: bool = Field(description="given by its links (no components): a geometry edit "
                             "moves each link's mass with its frame")
    units: dict[str, str]


class RunRow(_Answer):
    """A stored run: its status, progress (0–1), summary and (one run's, not a list's) request."""

    id: str
    created: float
    name: str
    model: str
    status: str
    message: str
    progress: float
    summary: dict[str, Any]
    request: dict[str, Any] | None = None


class StabilityRange(_Answer):
    """A self-stable speed range (m/s) and the modes that cross at its ends ("" if none)."""

    from_: float = Field(alias="from")
    to: float
    from_mode: str
    to_mode: str


class StabilityModel(_Answer):
    """One model's eigenvalues (1/s) by speed and mode, where it is self-stable, its modes."""

    kind: str
    title: str
    real: list[list[Number]]
    imag: list[list[Number]]
    stable: list[StabilityRange]
    modes: list[str] | None
    notes: str


class Stability(_Answer):
    """Eigenvalues against forward speed (m/s) of every model, and a closed loop if asked."""

    speed: list[float]
    wheel_rate: list[float]
    models: list[StabilityModel]
    explanation: str
    closed_loop_real: list[list[Number]] | None = None
    closed_loop_name: str | None = None
    closed_loop_model: str | None = None


class Eigenvalues(_Answer):
    """Eigenvalues (1/s): real and imaginary parts."""

    real: list[Number]
    imag: list[Number]


class Design(_Answer):
    """A controller's gains (rows: actuators' torques; columns: its states) and eigenvalues."""

    name: str
    gains: list[list[Number]]
    closed_loop: Eigenvalues
    open_loop: Eigenvalues
    stable: bool
    sampled: Eigenvalues = Field(description="the sampled loop's eigenvalues z (per period; "
                                 "stable: all |z| < 1)")
    sampled_stable: bool | None = Field(description="every |z| < 1 (None: not analysed, a "
                                        "delay too long)")
    period: float = Field(description="s")
    delay: int = Field(description="sampling periods")
    attraction: float | None = Field(
        None, description="region of attraction along lean on the nonlinear model (rad): the "
        "largest start recovered (None: not asked, or the sampled loop is unstable)")
    attraction_max: float = Field(description="the largest lean start tried (rad)")
    verdict: str = Field(description="what a run does, in words")


class Turn(_Answer):
    """A steady turn (SI, rad) and the eigenvalues (1/s) of the model linearised about it."""

    speed: float
    lean: float
    steer: float
    pitch: float
    steer_torque: float
    yaw_rate: float
    radius: Number
    lateral_acceleration: float
    rider_lean: Number
    hip_torque: Number
    wheel_acceleration: float
    residual: float
    eigenvalues: Eigenvalues
    stable: bool


class TurnMap(_Answer):
    """A steer-torque map over leans (rad) and speeds (m/s), by lean then speed.

    The steady steer torque (N m) and the largest real part of the eigenvalues about the turn
    (1/s), null where there is no turn; ``reversal_speed`` (m/s, per lean): where the torque
    changes sign.
    """

    speed: list[float]
    lean: list[float]
    steer_torque: list[list[Number]]
    growth_rate: list[list[Number]]
    reversal_speed: list[Number]
    failed: int


class HandsFree(_Answer):
    """A branch of hands-free circles: lean, steer (rad), speed (m/s), radius (m) by point."""

    lean: list[float]
    steer: list[float]
    speed: list[float]
    radius: list[Number]
    start_speed: float
    folds: list[int]
    stopped: str
    growth_rate: list[Number]


class CourseInfo(_Answer):
    """A bundled course: its name, what it is, its file (TOML), and its ground.

    The centre line (m, ground axes: x forward at the start, y right; at most 1000 points), the
    corridor's half width (m) and the cones.
    """

    name: str
    description: str
    toml: str
    x: list[float]
    y: list[float]
    half_width: float
    cones: list[dict[str, Any]]


class Packed(_Answer):
    """An array as little-endian float64 bytes in base64, C order, with its shape."""

    dtype: Literal["<f8"]
    shape: list[int]
    base64: str


class Variable(_Answer):
    """A run's variable: its dimensions, units, name and values (lists or packed)."""

    dims: list[str]
    units: str
    long_name: str
    values: Packed | list[Any]


class RunData(_Answer):
    """A run's outputs at most ``max_points`` samples: time (s), every variable, the attrs."""

    id: str
    time: Packed | list[Number]
    labels: dict[str, list[str]]
    variables: dict[str, Variable]
    attrs: dict[str, Any]
    samples: int


class Scene(_Answer):
    """The bicycle's parts at rest and, per frame, each link's 4×4 motion (row-major)."""

    time: list[float]
    parts: list[dict[str, Any]]
    ties: list[dict[str, Any]]
    motions: list[list[list[float]]]


class CourseRide(_Answer):
    """A course ridden: its centre line, the rear contact's track, and the results.

    Positions and the lateral error in m (ground axes: x forward at the start, y right); the
    run's 3D motion (``scene``, as ``GET /api/runs/{id}/scene``) where frames were asked for.
    """

    course: str
    course_x: list[float]
    course_y: list[float]
    half_width: float
    cones: list[dict[str, Any]]
    time: list[float]
    x: list[float]
    y: list[float]
    lateral_error: list[float]
    course_s: list[float]
    finished: bool
    message: str
    lateral_rms: float
    lateral_max: float
    heading_max: float
    peak_torques: dict[str, float]
    scene: Scene | None = None


class OptimalResult(_Answer):
    """An optimal manoeuvre solved: the nodes (SI, rad), the torques (N m), how it ended.

    ``cost`` J = ∫ Σ T² dt (N² m² s); ``replay_error`` the largest difference of the optimal
    torques run open loop through the simulator from the nodes; the course's centre line and
    the path-following controller's track (positions in m, ground axes) where it was a course;
    ``scene`` the replayed run's 3D motion.
    """

    success: bool
    status: str
    message: str
    cost: float
    iterations: int
    solve_time: float
    violation: float
    replay_error: float
    time: list[float]
    x: list[float]
    y: list[float]
    lean: list[float]
    steer: list[float]
    speed: list[float]
    torques: dict[str, list[float]]
    course_x: list[float]
    course_y: list[float]
    half_width: float | None
    cones: list[dict[str, Any]]
    controller_x: list[float]
    controller_y: list[float]
    scene: Scene | None = None


class OptimalJob(_Answer):
    """An optimisation's state, its iterations so far, and once ended its result.

    ``status``: queued, running, done, failed or cancelled; ``history``: (iteration, cost
    N² m² s, constraint violation) each iteration.
    """

    id: str
    status: Literal["queued", "running", "done", "failed", "cancelled"]
    iteration: int
    cost: float | None
    violation: float | None
    history: list[list[float]]
    message: str
    result: OptimalResult | None = None
