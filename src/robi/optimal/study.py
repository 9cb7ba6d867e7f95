"""The optimal-effort study: each rider's least effort for a manoeuvre over speeds.

The riders are the course study's (:data:`robi.study.courses.RIDERS`): ``rigid`` (a rider of
``rider_mass`` kg rigid on the frame, or the bicycle as it is), ``passive`` (the upper body on a
hip hinge, steered), ``active`` (steer and hip torque) and ``hands-free`` (the hip alone). The
manoeuvre is a course (its corridor at every node; the drive torque free to hold the speed,
weighted like the others) or the reference lane change (``offset`` m in ``duration`` s, no
drive torque). Each (rider, speed) is one case, solved here (a process per core) or on a Dask
cluster (``scheduler``, as every study).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from robi.optimal.collocation import OptimalError, course_manoeuvre, lane_change

__all__ = ["RESULTS", "optimal_study", "write_optimal_report"]

#: a study's results per (rider, speed), with units
RESULTS = {"feasible": "1", "cost": "N^2 m^2 s", "peak_steer_torque": "N m",
           "peak_hip_torque": "N m", "peak_wheel_torque": "N m", "lateral_max": "m",
           "replay_error": "1", "iterations": "1", "solve_time": "s", "final_speed": "m/s"}


def _models(bicycle, riders, rider_mass, stiffness, damping):
    """Give the course study's riders' bicycles; a refusal in this module's words."""
    from robi.study.courses import CourseError, rider_bicycles

    try:
        return rider_bicycles(bicycle, riders, rider_mass, stiffness, damping)
    except CourseError as exc:
        raise OptimalError(str(exc)) from None


def optimal_study(bicycle, speeds: Sequence[float], course=None, riders: Sequence[str] = (
        "rigid",), rider_mass: float = 0.0, stiffness: float = 200.0, damping: float = 20.0,
        offset: float = 3.0, duration: float = 4.0, nodes: int | None = None,
        scheduler: str | None = None, progress=None):
    """Solve each rider's least-effort manoeuvre at each speed; the results as a Dataset.

    Parameters
    ----------
    bicycle : Bicycle
        The bicycle (a rider added with ``rider_mass`` kg, or the one it has).
    speeds : sequence of float
        Start speeds (m/s).
    course : robi.course.Course, optional
        The course ridden within its corridor (the drive torque free); default the lane change
        of ``offset`` m (to the right) in ``duration`` s with no drive torque.
    riders : sequence of str
        Of rigid, passive, active, hands-free.
    rider_mass, stiffness, damping : float
        The rider (kg) and a leaning rider's hip hinge (N m/rad, N m s/rad).
    nodes : int, optional
        Collocation nodes (default: the lane change's 101, a course's one every 0.2 s).
    scheduler : str, optional
        None (here), "local" or a Dask scheduler's address.

    Returns
    -------
    xarray.Dataset
        :data:`RESULTS` over (rider, speed), with units; a case IPOPT did not solve is not
        feasible (its other results NaN).
    """
    from robi.models import model_of
    from robi.study._tasks import run_tasks
    from robi.study.courses import RIDERS, rider_speed_table

    speeds = [float(v) for v in speeds]
    if not speeds or len(speeds) > 50 or not all(0.5 <= v <= 30.0 for v in speeds):
        raise OptimalError(f"speeds = {speeds[:5]}: allowed: 1 to 50 speeds of 0.5 to 30 m/s")
    base, hinged = _models(bicycle, tuple(riders), rider_mass, stiffness, damping)
    tasks = [(r, v) for r in riders for v in speeds]

    def case(task):
        rider, v = task
        lean, steer_by = RIDERS[rider]
        model = model_of(hinged if lean else base, "whipple")
        if course is not None:
            solved = course_manoeuvre(model, course, v, actuators=(*steer_by, "wheel"),
                                      nodes=nodes)
        else:
            solved = lane_change(model, speed=v, offset=offset, duration=duration,
                                 actuators=steer_by, **({"nodes": nodes} if nodes else {}))
        row = dict.fromkeys(RESULTS, math.nan)
        row["feasible"] = float(solved.success)
        row["iterations"], row["solve_time"] = solved.iterations, solved.solve_time
        if solved.success:
            names = list(model.actuators)
            peak = np.abs(solved.torques).max(axis=0)
            run, error = solved.replay()
            row.update({"cost": solved.cost, "peak_steer_torque": peak[names.index("steer")],
                        "peak_hip_torque": (peak[names.index("rider_lean")]
                                            if "rider_lean" in names else 0.0),
                        "peak_wheel_torque": peak[names.index("wheel")],
                        "lateral_max": (float(np.abs(solved.problem["lateral"]).max())
                                        if "lateral" in solved.problem else math.nan),
                        "replay_error": error,
                        "final_speed": float(np.asarray(solved.run().speed)[-1])})
        return task, row

    done = run_tasks(case, tasks, scheduler, progress=progress)
    what = (f"course {course.name}" if course is not None else
            f"lane change {offset:g} m in {duration:g} s")
    return rider_speed_table(done, riders, speeds, RESULTS, {
        "manoeuvre": what, "course_toml": course.to_toml() if course else "",
        "bicycle_name": bicycle.name, "rider_mass_kg": rider_mass,
        "stiffness_n_m_per_rad": stiffness, "damping_n_m_s_per_rad": damping,
        "solver": "IPOPT through CasADi, Hermite-Simpson collocation"})


def write_optimal_report(ds, folder) -> object:
    """Write ``optimal.html`` (a table and a figure per quantity) and ``optimal.nc``."""
    import html
    from pathlib import Path

    from matplotlib.figure import Figure

    from robi.integrate.result import save_dataset
    from robi.study._report import figure_png, figure_sections, table_block, write_page

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    save_dataset(ds, folder / "optimal.nc")
    figs = {}
    for key, label, log in (("cost", "least effort J / (N² m² s)", True),
                            ("peak_steer_torque", "peak steer torque / (N m)", False),
                            ("peak_hip_torque", "peak hip torque / (N m)", False)):
        fig = Figure(figsize=(7, 3.6), layout="constrained")
        ax = fig.subplots()
        for rider in ds.rider.values:
            ax.plot(ds.speed, ds.sel(rider=rider)[key], "o-", label=str(rider))
        if log and np.nanmin(ds[key].values, initial=np.inf) > 0:
            ax.set_yscale("log")
        ax.set_xlabel("speed at the start / (m/s)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        figs[label] = figure_png(fig)
    head = "".join(f"<th>{html.escape(str(v))} m/s</th>" for v in ds.speed.values)
    rows = []
    for rider in ds.rider.values:
        cells = []
        for v in ds.speed.values:
            c = ds.sel(rider=rider, speed=v)
            cells.append(f"<td>{float(c.cost):.4g} (steer {float(c.peak_steer_torque):.3g}, "
                         f"hip {float(c.peak_hip_torque):.3g} N m)</td>" if c.feasible else
                         "<td>not solved</td>")
        rows.append(f"<tr><th>{html.escape(str(rider))}</th>{''.join(cells)}</tr>")
    table = f"<table><tr><th>rider</th>{head}</tr>{''.join(rows)}</table>"
    a = ds.attrs
    parts = [f"<h1>Optimal {html.escape(a['manoeuvre'])}: bicycle "
             f"{html.escape(a['bicycle_name'])}</h1>",
             f"<p>The least effort J = ∫ Σ T² dt of each rider ({html.escape(a['solver'])}; "
             "each optimum replayed open loop through the simulator). Each cell: J in N² m² s "
             "and the peak torques.</p>", table_block(table)]
    parts += figure_sections(figs)
    if a.get("course_toml"):
        parts += ["<h2>The course</h2>", f"<pre>{html.escape(a['course_toml'])}</pre>"]
    return write_page(folder / "optimal.html", f"ROBI optimal {a['manoeuvre']}", parts)
