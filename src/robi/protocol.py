"""The one model interface: what a bicycle model implements to plug into ROBI.

Simulate (open and closed loop), controller design, the studies, the 3D scene, the CLI and the
web app use a model only through :class:`BicycleModel`; the one place that names the models is
:mod:`robi.models`. A new model (the way SciPy's ``OdeSolver`` docstring lists what a new solver
must do):

1. is a class with the attributes and methods of :class:`BicycleModel`, in SI units and rad;
2. keeps its compiled constants in a named tuple of its own class (``dynamics``), and registers
   that class with its compiled right-hand side by
   :func:`robi.integrate.rk.register_dynamics`, so the integrator, the sampled-control loop and
   the sweeps run it without knowing it;
3. follows the sign convention below in every input and output;
4. is added to :mod:`robi.models` with :func:`robi.models.register_model` (a factory from a
   bicycle description), which makes it a choice of the CLI and the web app.

**The sign convention** (every model, every input, output, option and field): Meijaard et al.
(2007) axes, x forward, y right, z down; lean (roll) and steer positive to the right; a positive
wheel (drive) torque speeds the bicycle up; wheel rates positive when rolling forward. A model's
internal coordinates (ROBI's DH frames, Moore's coordinates of the Whipple bicycle) may differ:
it converts at its edge (``initial_state``, ``input_view``, ``outputs`` and the right-hand side
it registers).

**The actuators** are three torques (N m), named :data:`ACTUATORS`: lean (about the roll axis,
between ground and rear frame), steer (between rear frame and front assembly) and wheel (drive).
Torque inputs are written in these names for every model; expressions read the state as
``lean``, ``steer``, ``wheel`` and their rates (rad, rad/s) through ``input_view``. A model with
a leaning rider has a fourth, ``rider_lean`` (between rear frame and the rider's upper body):
a model lists its own in ``actuators``, :data:`ACTUATORS` first.

**Optional** (used where a model has them, :func:`robi.study.compare.compare`): a method
``mode_names(speed) -> list[str]`` naming the eigenvalues of ``linearise(speed)``'s A, sorted
by real then imaginary part ("weave", "capsize", ...), and a property ``notes -> dict[str,
str]`` saying in words what the model made of the description (what it dropped, what it
assumed).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from robi.bicycle import Bicycle
from robi.inputs import ACTUATORS, InputProgram
from robi.integrate.result import Run

__all__ = ["ACTUATORS", "SENSED", "BicycleModel"]

#: what a controller measures, in this order: lean, steer (rad), their rates (rad/s), wheel rate
SENSED = ("lean", "steer", "lean_rate", "steer_rate", "wheel_rate")


@runtime_checkable
class BicycleModel(Protocol):
    """A bicycle model, as simulate, control, studies, scene, CLI and web see it.

    Attributes
    ----------
    kind : str
        The model's name in :mod:`robi.models` ("robi", "whipple", ...).
    title : str
        A line that names it for people.
    bicycle : Bicycle or None
        The description it was built from (None for one built from its own parameters).
    state : tuple of str
        Names of the integrated state's entries, in order.
    state_units : tuple of str
        Their units.
    actuators : tuple of str
        Its torque inputs: :data:`ACTUATORS`, then any of its own (``rider_lean``).
    dynamics : NamedTuple
        The compiled constants, of a class registered with the integrator.
    sensors : tuple of (ndarray, float)
        Indices into the state of :data:`SENSED` (the wheel rate positive forward after
        multiplying by ``speed_scale``'s sign), and ``speed_scale`` (m/rad): the speed (m/s)
        per unit of that state entry; with a leaning rider two more, its lean and lean rate.
    messages : Mapping[int, str]
        A run's message for each status (0 done, 1 + e event e, −1 failed, −2 cancelled).
    lqr_defaults : Mapping[str, Any]
        What :func:`robi.control.lqr` uses when not told: ``actuators``, ``Q``, ``R``,
        ``integral``.
    pid_defaults : Mapping[str, Any]
        A fixed PID on lean that balances it near its design speeds: ``kp``, ``kd``, ``ki``
        and ``actuator`` (:func:`robi.control.pid`).
    default_fall_angle : float
        The lean (rad) at which a run stops unless told otherwise.
    """

    kind: str
    title: str
    bicycle: Bicycle | None
    state: tuple[str, ...]
    state_units: tuple[str, ...]
    actuators: tuple[str, ...]
    messages: Mapping[int, str]
    lqr_defaults: Mapping[str, Any]
    pid_defaults: Mapping[str, Any]
    default_fall_angle: float

    @property
    def dynamics(self) -> Any:
        """The compiled constants (a named tuple of a registered class)."""
        ...

    @property
    def sensors(self) -> tuple[np.ndarray, float]:
        """State indices of :data:`SENSED` and the speed per unit wheel-rate entry (m/rad)."""
        ...

    def initial_state(self, speed: float, lean: float = 0.0, steer: float = 0.0,
                      lean_rate: float = 0.0, steer_rate: float = 0.0) -> np.ndarray:
        """Give the integrated state (``state``) of a start, constraints solved.

        Parameters
        ----------
        speed : float
            Forward speed (m/s).
        lean, steer : float
            Lean and steer (rad, positive to the right).
        lean_rate, steer_rate : float
            Their rates (rad/s).

        Returns
        -------
        ndarray
            y0, in the units of ``state_units``.
        """
        ...

    def events(self, fall_angle: float) -> tuple[np.ndarray, np.ndarray]:
        """Give the terminal events: (limits, state indices).

        A run stops when |y[index]| reaches the limit. The first is the fall, |lean| reaching
        ``fall_angle`` (rad; any value in (0, π] is accepted, else SimulationError); a model may
        cap it where its geometry stops describing a bicycle (the Whipple bicycle lies on the
        ground at 1.5 rad).
        """
        ...

    def input_view(self, Y: np.ndarray) -> np.ndarray:
        """Give what torque programs read of states Y (m, len(state)).

        Returns
        -------
        ndarray
            (m, 6): lean, steer, wheel angle (rad), lean rate, steer rate, wheel rate (rad/s).
        """
        ...

    def linearise(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Linearise about upright, straight running.

        Parameters
        ----------
        speed : float
            Forward speed (m/s).

        Returns
        -------
        A, B : ndarray
            4×4 and 4×3 of ẋ = A x + B u, x = (lean, steer, lean rate, steer rate) in rad and
            rad/s, u = the :data:`ACTUATORS` torques (N m); with a leaning rider 6×6 and 6×4,
            x = (lean, steer, rider lean, their rates), u = the ``actuators``.
        """
        ...

    def outputs(self, T: np.ndarray, Y: np.ndarray, program: InputProgram, run: dict,
                torques: np.ndarray | None = None) -> Run:
        """Build every output of the sampled states Y at times T (s).

        Parameters
        ----------
        T, Y : ndarray
            Sample times (s) and states.
        program : InputProgram
            The torque inputs (their torques at each sample unless ``torques`` is given).
        run : dict
            Metadata of the run (solver, status, start), copied into the attrs.
        torques : ndarray, optional
            The :data:`ACTUATORS` torques per sample (N m).

        Returns
        -------
        Run
            With ``time``, ``lean``, ``steer``, ``lean_rate``, ``steer_rate``, ``wheel_rate``
            (the driven wheel, positive forward), ``speed`` and ``torque`` at least.
        """
        ...

    def with_bicycle(self, bicycle: Bicycle) -> BicycleModel:
        """Build the same kind of model for another bicycle (a rider moved, a part changed)."""
        ...
