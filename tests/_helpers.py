"""Helpers the tests share (imported as ``from _helpers import ...``; ``tests`` is on the path)."""

from __future__ import annotations

import contextlib

import numpy as np
from scipy.spatial.transform import Rotation

from robi.arm.chain import DHChain


def random_box_inertia(rng: np.random.Generator, mass: float) -> np.ndarray:
    """Inertia about the COM of a randomly sized, randomly turned solid box (kg m²)."""
    a, b, c = rng.uniform(0.05, 1.0, 3)
    principal = mass / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = Rotation.random(random_state=rng).as_matrix()
    return R @ np.diag(principal) @ R.T


def random_chain(rng: np.random.Generator, n: int, tree: str = "") -> DHChain:
    """A random n-link revolute DH chain with random, physically valid inertias.

    ``tree``: a random tree instead, every joint with a random rigid placement in its parent's
    frame; ``"any"`` draws each link's parent from the links before it or the base,
    ``"depth-first"`` from link i−1's ancestors, itself or the base (each subtree numbered
    contiguously, the order Pinocchio's CRBA needs).
    """
    dh = np.column_stack([
        rng.uniform(-np.pi, np.pi, n), rng.uniform(-0.5, 0.5, n),
        rng.uniform(-0.5, 0.5, n), rng.uniform(-np.pi, np.pi, n),
    ])
    mass = rng.uniform(0.5, 5.0, n)
    com = rng.uniform(-0.4, 0.4, (n, 3))
    inertia = np.array([random_box_inertia(rng, m) for m in mass])
    g = rng.normal(size=3)
    g *= 9.81 / np.linalg.norm(g)
    if not tree:
        return DHChain(dh, mass, com, inertia, g)
    parent = np.zeros(n, dtype=int)
    for i in range(n):
        if tree == "any":
            parent[i] = rng.integers(-1, i)
        else:
            path = [-1]
            k = i - 1
            while k >= 0:
                path.append(k)
                k = parent[k]
            parent[i] = rng.choice(path)
    placement = np.tile(np.eye(4), (n, 1, 1))
    placement[:, :3, :3] = Rotation.random(n, random_state=rng).as_matrix()
    placement[:, :3, 3] = rng.uniform(-0.5, 0.5, (n, 3))
    return DHChain(dh, mass, com, inertia, g, parent, placement)


def legends_inside(fig) -> None:
    """Every legend of ``fig`` lies inside the figure and clear of every panel."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    box = fig.bbox
    panels = [ax.get_window_extent(renderer) for ax in fig.axes]
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert legends
    for legend in legends:
        extent = legend.get_window_extent(renderer)
        assert box.x0 <= extent.x0 and extent.x1 <= box.x1 and box.y0 <= extent.y0
        assert not any(extent.overlaps(p) for p in panels)



#: Debian's Chromium, driven by Playwright (never a downloaded browser), and its headless flags
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader"]


@contextlib.contextmanager
def live_server(app):
    """Serve ``app`` with uvicorn on a free loopback port in a thread; yield its URL."""
    import socket
    import threading
    import time

    import uvicorn

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    end = time.monotonic() + 30
    while not srv.started and time.monotonic() < end:
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        srv.should_exit = True
        thread.join(10)


@contextlib.contextmanager
def browser_page(url: str, width: int = 1500, height: int = 1100):
    """A Chromium page on ``url``, once the GUI says it is ready; its page errors in ``.errors``."""
    from pathlib import Path

    from playwright.sync_api import sync_playwright

    assert Path(CHROMIUM).exists(), "Debian's chromium is not installed: run `make test`"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": width, "height": height},
                                    accept_downloads=True)
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(url)
            page.wait_for_selector("body[data-ready='1']", timeout=60_000)
            page.errors = errors
            yield page
        finally:
            browser.close()
