"""Compile ROBI's numerical code ahead of the first run: ``robi warm``, and a server's start.

A fresh install (or upgrade) compiles its numba kernels on first use, a minute or more per kind
of run on a small machine, and keeps them in the versioned cache (:mod:`robi._jit`); later
processes load them in milliseconds. :func:`warm` runs one tiny case of each kind of run there
is, for every registered model (:mod:`robi.models`): a plain run, a run with a leaning rider
(models that have one), a controlled run (the sampled loop of an LQR controller) and, for models
that turn, a short course ridden by the path-following controller. With a filled cache it takes
a fraction of a second.
"""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["tasks", "warm"]


def tasks() -> list[tuple[str, Callable[[], object]]]:
    """Give the cases that compile every kind of run: (what, call), in order.

    The bicycle is ``robi-components`` with a 70 kg rider, rigid, then leaning on its hip.
    """
    from robi.bicycle import load
    from robi.control import make_controller
    from robi.models import entries
    from robi.simulation import simulate

    rigid = load("robi-components").with_rider(mass=70.0)
    leaning = rigid.with_rider(mass=70.0, hinge={"stiffness": 300.0, "damping": 20.0})
    out: list[tuple[str, Callable[[], object]]] = []
    for e in entries():
        bicycles = [("", rigid)] + ([(" with a leaning rider", leaning)]
                                    if e.can("rider_lean") else [])
        for words, bike in bicycles:
            def plain(e=e, bike=bike) -> object:
                return simulate(e.build(bike), 0.05, 5.0, lean0=0.01)

            def controlled(e=e, bike=bike) -> object:
                model = e.build(bike)
                return simulate(model, 0.05, 5.0, lean0=0.01,
                                controller=make_controller("lqr", model, 5.0))

            out.append((f"{e.title}{words}", plain))
            out.append((f"{e.title}{words}, controlled", controlled))
        if e.can("turns"):
            def course(e=e) -> object:
                from robi.course import preset
                from robi.study.courses import ride

                return ride(e.build(rigid), preset("lane-change"), 5.0, t_max=0.2)

            out.append((f"{e.title}, a course ridden", course))
    return out


def warm(progress: Callable[[int, int, str], None] | None = None) -> list[tuple[str, float]]:
    """Compile (or load) the code of every kind of run; give (what, seconds) for each.

    ``progress(done, total, what)`` is called before each case (``done`` cases finished) and
    once at the end (``done == total``, ``what`` empty).
    """
    todo = tasks()
    times = []
    for k, (what, call) in enumerate(todo):
        if progress is not None:
            progress(k, len(todo), what)
        t = time.perf_counter()
        call()
        times.append((what, time.perf_counter() - t))
    if progress is not None:
        progress(len(todo), len(todo), "")
    return times
