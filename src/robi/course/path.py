"""A course's centre line on the ground: sampled, and the nearest point to a bicycle.

The ground axes are the project's (Meijaard et al. 2007): x forward from the start, y to the
right, z down, so a heading ψ (rad) grows turning right and a curvature κ (1/m) is positive
for a right turn: dx/ds = cos ψ, dy/ds = sin ψ, dψ/ds = κ(s), s the arclength (m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["CoursePath", "clothoid", "integrate_curvature"]


def clothoid(x0: float, y0: float, heading0: float, kappa0: float, kappa1: float,
             length: float, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points at arclengths ``s`` (m, increasing, 0 to ``length``) of a clothoid.

    From (x0, y0) at ``heading0`` (m, m, rad), its curvature going linearly from ``kappa0`` to
    ``kappa1`` (1/m): the heading is a quadratic of s, and the position its cosine and sine
    integrated by 8-point Gauss–Legendre quadrature on each interval between samples (exact to
    round-off for intervals of a metre or less on any bicycle course). A straight (both
    curvatures zero) and an arc (equal) are clothoids too, in closed form.

    Returns
    -------
    x, y, heading : ndarray
        m, m, rad.
    """
    s = np.asarray(s, float)
    rate = (kappa1 - kappa0) / length  # dκ/ds (1/m²)

    def psi(u):
        return heading0 + kappa0 * u + 0.5 * rate * u * u

    heading = psi(s)
    if rate == 0.0:
        if kappa0 == 0.0:
            return x0 + s * math.cos(heading0), y0 + s * math.sin(heading0), heading
        r = 1.0 / kappa0
        return (x0 + r * (np.sin(heading) - math.sin(heading0)),
                y0 - r * (np.cos(heading) - math.cos(heading0)), heading)
    nodes, weights = np.polynomial.legendre.leggauss(8)
    lo = np.concatenate([[0.0], s[:-1]])
    half = 0.5 * (s - lo)
    u = (lo + half)[:, None] + half[:, None] * nodes[None, :]
    dx = (half[:, None] * weights * np.cos(psi(u))).sum(axis=1)
    dy = (half[:, None] * weights * np.sin(psi(u))).sum(axis=1)
    return x0 + np.cumsum(dx), y0 + np.cumsum(dy), heading


def integrate_curvature(s: np.ndarray, kappa: np.ndarray, x0: float = 0.0, y0: float = 0.0,
                        heading0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate a sampled curvature κ(s) (1/m) into (x, y, heading) (m, m, rad).

    The heading by the trapezoid rule, the position by Simpson's rule on the midpoints: for a
    check of :func:`clothoid`, and for paths given by their curvature.
    """
    s, kappa = np.asarray(s, float), np.asarray(kappa, float)
    ds = np.diff(s)
    heading = heading0 + np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * ds)])
    mid = 0.5 * (heading[1:] + heading[:-1]) + (kappa[:-1] - kappa[1:]) * ds / 8  # ψ(s+ds/2)
    cx = (np.cos(heading[:-1]) + 4 * np.cos(mid) + np.cos(heading[1:])) / 6
    sy = (np.sin(heading[:-1]) + 4 * np.sin(mid) + np.sin(heading[1:])) / 6
    x = x0 + np.concatenate([[0.0], np.cumsum(cx * ds)])
    y = y0 + np.concatenate([[0.0], np.cumsum(sy * ds)])
    return x, y, heading


@dataclass(frozen=True)
class CoursePath:
    """A course's centre line, sampled along its arclength.

    Attributes
    ----------
    s, x, y, heading, curvature : ndarray
        Arclength (m), ground position (m; x forward at the start, y right), heading (rad,
        positive turning right) and curvature (1/m, positive turning right) at each sample.
    """

    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray

    @cached_property
    def _tree(self):
        """The samples' k-d tree (made once a path)."""
        from scipy.spatial import cKDTree

        return cKDTree(np.column_stack([self.x, self.y]))

    @property
    def length(self) -> float:
        """The course's length (m)."""
        return float(self.s[-1])

    def at(self, s: float | np.ndarray) -> tuple[np.ndarray, ...]:
        """Give (x, y, heading, curvature) at arclengths ``s`` (m), interpolated."""
        s = np.clip(np.asarray(s, float), 0.0, self.length)
        return tuple(np.interp(s, self.s, v) for v in (self.x, self.y, self.heading,
                                                       self.curvature))

    def nearest(self, x: np.ndarray, y: np.ndarray, near: float | None = None,
                window: float = 5.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Give, for ground points (m), the nearest point of the path.

        ``near`` (m): look only within ``window`` (m) of that arclength — a rider's progress,
        where the path passes the same place twice (a circle's start and end, the middle of a
        figure of eight).

        Returns
        -------
        s, lateral, heading : ndarray
            Its arclength (m), the signed distance to it (m, positive to the right of the
            path) and the path's heading there (rad). The nearest sample (a k-d tree, or the
            window's), then the foot of the perpendicular on the segment either side of it.
        """
        x, y = np.atleast_1d(np.asarray(x, float)), np.atleast_1d(np.asarray(y, float))
        if near is None:
            _, k = self._tree.query(np.column_stack([x, y]))
        else:
            lo, hi = np.searchsorted(self.s, [near - window, near + window])
            lo, hi = max(int(lo) - 1, 0), min(int(hi) + 1, self.s.size)
            d2 = (self.x[lo:hi, None] - x) ** 2 + (self.y[lo:hi, None] - y) ** 2
            k = lo + np.argmin(d2, axis=0)
        best_s = np.empty(x.size)
        best_d = np.full(x.size, np.inf)
        best_lat = np.empty(x.size)
        for j in (-1, 0):  # the segments before and after the nearest sample
            a = np.clip(k + j, 0, self.s.size - 2)
            ax, ay = self.x[a], self.y[a]
            bx, by = self.x[a + 1], self.y[a + 1]
            ex, ey = bx - ax, by - ay
            seg = np.maximum(ex * ex + ey * ey, 1e-300)
            t = np.clip(((x - ax) * ex + (y - ay) * ey) / seg, 0.0, 1.0)
            px, py = ax + t * ex, ay + t * ey
            d = np.hypot(x - px, y - py)
            cross = ex * (y - ay) - ey * (x - ax)  # > 0: to the right (y right of x)
            better = d < best_d
            best_d = np.where(better, d, best_d)
            best_s = np.where(better, self.s[a] + t * np.sqrt(seg), best_s)
            best_lat = np.where(better, np.sign(cross) * d, best_lat)
        heading = np.interp(best_s, self.s, self.heading)
        return best_s, best_lat, heading
