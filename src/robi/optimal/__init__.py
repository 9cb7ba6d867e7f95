"""Optimal manoeuvres: the least-effort torques that ride a manoeuvre, by direct collocation.

CasADi builds the problem from the compiled kernel's own equations
(:mod:`robi.optimal.equations`) and IPOPT solves it (:mod:`robi.optimal.collocation`).
"""

from robi.optimal.collocation import (
    COMPARED,
    OptimalError,
    OptimalManoeuvre,
    course_manoeuvre,
    lane_change,
)

__all__ = ["COMPARED", "OptimalError", "OptimalManoeuvre", "course_manoeuvre", "lane_change"]
