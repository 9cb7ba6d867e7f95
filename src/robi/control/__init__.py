"""Balance it: sampled-data controllers (PID, LQR, gain scheduling, speed hold) for any model."""

from robi.control.controller import (
    KINDS,
    LQR_DEFAULTS,
    Controller,
    Plant,
    closed_loop_eigenvalues,
    gain_scheduled,
    lqr,
    make_controller,
    pid,
    simulate_controlled,
)

__all__ = ["KINDS", "LQR_DEFAULTS", "Controller", "Plant", "closed_loop_eigenvalues",
           "gain_scheduled", "lqr", "make_controller", "pid", "simulate_controlled"]
