"""Helpers the tests share (imported as ``from _helpers import ...``; ``tests`` is on the path)."""

from __future__ import annotations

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

