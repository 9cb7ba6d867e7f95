"""The figure helper process (robi.viz.drawer): the same PNG as drawn here, and the caller
draws whenever the helper cannot (not ready, busy, stopped, hung, failing)."""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
import pytest

import robi
from robi.integrate.result import Run, read_netcdf
from robi.viz import plots
from robi.viz.drawer import MAX_FAILURES, Drawer

pytestmark = pytest.mark.slow  # the whole file: `make check` leaves it out

#: a helper that says it is ready, then never answers
HUNG = ("import pickle, struct, sys, time\n"
        "m = pickle.dumps(('ready', None))\n"
        "sys.stdout.buffer.write(struct.pack('>Q', len(m)) + m)\n"
        "sys.stdout.buffer.flush()\n"
        "time.sleep(600)\n")

@pytest.fixture(scope="module")
def runs():
    bike = robi.load("thesis-2006")
    return {"robi": robi.simulate(robi.RobiModel(bike), 2.0, 40.0),
            "whipple": robi.simulation.simulate(robi.model_of(bike, "whipple"), 2.0, 4.5,
                                                lean0=0.01)}


def _ready(drawer: Drawer, run, timeout: float = 120.0) -> bytes:
    """The first PNG the helper gives (it answers None while it starts)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        png = drawer.png(run, "first")
        if png is not None:
            return png
        time.sleep(0.1)
    raise AssertionError("the helper never answered")


def test_the_helper_draws_the_figure_drawn_here(runs):
    drawer = Drawer()
    try:
        drawer.start()
        assert drawer.png(runs["robi"], "t") is None  # still importing matplotlib: draw here
        _ready(drawer, runs["robi"])
        for kind, run in runs.items():
            for title in ("a title", None):
                got = drawer.png(run, title)
                assert got == plots.model_run_png(run, title), (kind, title)
                assert got[:8] == b"\x89PNG\r\n\x1a\n"
        assert drawer.drawn == 5 and drawer.failures == 0
    finally:
        drawer.close()


def test_a_busy_helper_leaves_the_figure_to_the_caller(runs):
    drawer = Drawer()
    try:
        _ready(drawer, runs["robi"])
        answers: list = []
        threads = [threading.Thread(target=lambda: answers.append(drawer.png(runs["robi"])))
                   for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        # one drew it; the others were told at once to draw it themselves (none waited)
        assert sum(a is not None for a in answers) >= 1 and None in answers
    finally:
        drawer.close()


def test_a_stopped_helper_is_started_again(runs):
    drawer = Drawer()
    try:
        first = _ready(drawer, runs["robi"])
        drawer._proc.kill()
        drawer._proc.wait()
        assert drawer.png(runs["robi"], "first") is None  # it had gone: draw here
        assert drawer.failures == 1
        assert _ready(drawer, runs["robi"]) == first  # and a new one draws the next
    finally:
        drawer.close()


def test_a_hung_helper_is_stopped_and_the_caller_draws(runs):
    drawer = Drawer(timeout=0.5, command=[sys.executable, "-c", HUNG])
    try:
        for k in range(1, MAX_FAILURES + 1):
            end = time.monotonic() + 30
            while drawer.failures < k and time.monotonic() < end:
                t = time.monotonic()
                assert drawer.png(runs["robi"]) is None  # starting, or hung: draw here
                assert time.monotonic() - t < 5  # never longer than the timeout (0.5 s)
            assert drawer.failures == k and drawer._proc is None  # the hung one stopped
        assert drawer.png(runs["robi"]) is None and drawer._proc is None  # none started again
    finally:
        drawer.close()


def test_a_figure_the_helper_cannot_draw_is_left_to_the_caller(runs):
    drawer = Drawer()
    try:
        _ready(drawer, runs["robi"])
        run = runs["robi"]
        variables = {k: v for k, v in run.variables.items() if k != "lean"}  # the figure's
        broken = Run(variables, run.coords, run.attrs)
        assert drawer.png(broken) is None
        assert drawer.failures == 0  # the helper itself is well and draws the next one
        assert drawer.png(runs["whipple"]) == plots.model_run_png(runs["whipple"])
    finally:
        drawer.close()


def test_the_web_app_serves_the_helpers_figure(runs, tmp_path):
    from fastapi.testclient import TestClient

    from robi.interfaces.web.app import create_app

    with TestClient(create_app(tmp_path, warm_up=True), base_url="http://127.0.0.1") as c:
        drawer = c.app.state.jobs.drawer
        thesis = c.get("/api/presets/thesis-2006").json()
        run_id = c.post("/api/runs", json={"bicycle": thesis, "initial": {"omega0": 40.0},
                                           "solver": {"t_end": 1.0}}).json()["id"]
        while c.get(f"/api/runs/{run_id}", params={"wait": 1}).json()["status"] == "running":
            pass
        _ready(drawer, runs["robi"])
        before = drawer.drawn
        r = c.get(f"/api/runs/{run_id}/download/png")
        assert r.status_code == 200 and r.headers["content-type"] == "image/png"
        assert drawer.drawn == before + 1  # drawn by the helper (before: on a server thread)
        row = c.get(f"/api/runs/{run_id}").json()
        here = plots.model_run_png(read_netcdf(tmp_path / "runs" / f"{run_id}.nc"),
                                   row["name"])
        assert np.array_equal(np.frombuffer(r.content, np.uint8), np.frombuffer(here, np.uint8))
    assert drawer._proc is None  # stopped with the app


@pytest.mark.parametrize("size", ["small", "large"])
def test_a_stopped_helper_holds_no_download(runs, monkeypatch, size):
    """Issue 33, finding 3: a helper stopped by SIGSTOP held a PNG download for > 240 s.

    The request's write had no deadline (a large run fills the pipe that nobody reads), and a
    small one waited the whole figure timeout. Now the helper acknowledges at once or is taken
    for stopped, killed, and the caller draws; the next figure has a new helper.
    """
    import os
    import signal

    import robi.viz.drawer as drawer_module

    monkeypatch.setattr(drawer_module, "STALL", 1.0)
    run = runs["robi"]
    if size == "large":  # a pickle far over a pipe's 64 KiB
        run = robi.simulate(robi.RobiModel(robi.load("thesis-2006")), 10.0, 40.0,
                            output_dt=0.001)
    drawer = Drawer(timeout=60.0)
    try:
        _ready(drawer, runs["robi"])
        stopped = drawer._proc
        os.kill(stopped.pid, signal.SIGSTOP)
        t = time.monotonic()
        assert drawer.png(run, "stopped") is None  # the caller draws
        assert time.monotonic() - t < 5.0  # STALL (1 s), not the figure's 60 s, nor forever
        assert stopped.poll() is not None and drawer.failures == 1  # killed
        assert _ready(drawer, runs["robi"])[:8] == b"\x89PNG\r\n\x1a\n"  # a new helper draws
        assert drawer._proc is not stopped
    finally:
        drawer.close()


def test_close_does_not_wait_for_ever_on_a_drawing_thread(runs, monkeypatch):
    import robi.viz.drawer as drawer_module

    monkeypatch.setattr(drawer_module, "STALL", 0.2)
    drawer = Drawer(timeout=0.5, command=[sys.executable, "-c", HUNG])
    drawer._lock.acquire()  # a drawing thread that holds the lock and never returns
    try:
        drawer._start()
        t = time.monotonic()
        drawer.close()
        assert time.monotonic() - t < 3.0 and drawer._proc is None
    finally:
        drawer._lock.release()
