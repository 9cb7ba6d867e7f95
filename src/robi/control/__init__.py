"""Balance it: sampled-data controllers for any model.

PID, LQR, gain scheduling and a speed hold, designed through the model interface
(:mod:`robi.protocol`) and run by :func:`robi.simulation.simulate`.
"""

from robi.control.controller import STATE, Controller, pid
from robi.control.design import (
    KINDS,
    closed_loop_eigenvalues,
    gain_scheduled,
    lqr,
    make_controller,
    sampled_loop_eigenvalues,
)

__all__ = ["KINDS", "STATE", "Controller", "closed_loop_eigenvalues", "gain_scheduled", "lqr",
           "make_controller", "pid", "sampled_loop_eigenvalues"]
