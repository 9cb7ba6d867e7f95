"""Shapes against independent numerical integration; placements; sums; bad dimensions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from robi.bicycle.bodies import (
    MATERIALS,
    Annulus,
    Body,
    Cuboid,
    Disk,
    HollowCylinder,
    MassProperties,
    Placement,
    PointMass,
    ShapeError,
    SolidCylinder,
    combine,
)

N = 400_000


def _cylinder_points(rng, r_in, r_out, length):
    # uniform in the annulus area: r² uniform between r_in² and r_out²
    r = np.sqrt(rng.uniform(r_in**2, r_out**2, N))
    phi = rng.uniform(0, 2 * np.pi, N)
    z = rng.uniform(-length / 2, length / 2, N)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _sampled_unit_inertia(pts):
    c = pts - pts.mean(0)
    r2 = (c**2).sum(1)
    return (r2[:, None, None] * np.eye(3) - c[:, :, None] * c[:, None, :]).mean(0)


@pytest.mark.parametrize(
    ("shape", "sampler"),
    [
        (HollowCylinder(0.6, 0.02, 0.003), lambda rng: _cylinder_points(rng, 0.017, 0.02, 0.6)),
        (Annulus(0.355, 0.31, 0.04), lambda rng: _cylinder_points(rng, 0.31, 0.355, 0.04)),
        (SolidCylinder(0.1, 0.05), lambda rng: _cylinder_points(rng, 0.0, 0.05, 0.1)),
        (Disk(0.1, 0.006), lambda rng: _cylinder_points(rng, 0.0, 0.1, 0.006)),
        (Cuboid(0.3, 0.35, 0.48),
         lambda rng: rng.uniform(-0.5, 0.5, (N, 3)) * [0.3, 0.35, 0.48]),
    ],
)
def test_inertia_matches_monte_carlo_integration(shape, sampler, rng):
    pts = sampler(rng)
    sampled = _sampled_unit_inertia(pts)
    np.testing.assert_allclose(shape.unit_inertia(), sampled, rtol=1e-2,
                               atol=1e-2 * np.abs(sampled).max())


def test_volumes_by_rejection_sampling(rng):
    tube = HollowCylinder(0.5, 0.03, 0.01)
    box = rng.uniform(-1, 1, (N, 3)) * [0.03, 0.03, 0.25]
    r = np.hypot(box[:, 0], box[:, 1])
    inside = (r <= 0.03) & (r >= 0.02)
    assert tube.volume() == pytest.approx(inside.mean() * 0.06 * 0.06 * 0.5, rel=1e-2)


def test_placement_moves_com_and_turns_inertia(rng):
    shape, steel = Cuboid(0.1, 0.2, 0.5), MATERIALS["mild_steel"]
    R = Rotation.random(random_state=rng).as_matrix()
    p = rng.normal(size=3)
    placed = Body(shape, steel, Placement(p, R)).mass_properties()
    local = Body(shape, steel).mass_properties()
    assert placed.mass == pytest.approx(local.mass)
    np.testing.assert_allclose(placed.com, p)
    np.testing.assert_allclose(placed.inertia, R @ local.inertia @ R.T, atol=1e-14)
    # invariants: eigenvalues unchanged by the turn; the point of placement only moves the COM
    np.testing.assert_allclose(np.linalg.eigvalsh(placed.inertia),
                               np.linalg.eigvalsh(local.inertia), rtol=1e-12)


def test_between_points_the_axis_from_start_to_end():
    pl = Placement.between([0, 0, 0], [0, 3, 4])
    np.testing.assert_allclose(pl.position, [0, 1.5, 2])
    np.testing.assert_allclose(pl.rotation[:, 2], [0, 0.6, 0.8])
    np.testing.assert_allclose(pl.rotation.T @ pl.rotation, np.eye(3), atol=1e-15)


def test_combine_is_the_sum_of_its_parts(rng):
    parts = [Body(HollowCylinder(0.5, 0.02, 0.002), MATERIALS["mild_steel"],
                  Placement(rng.normal(size=3), Rotation.random(random_state=rng).as_matrix())
                  ).mass_properties() for _ in range(5)]
    total = combine(parts)
    assert total.mass == pytest.approx(sum(p.mass for p in parts))
    np.testing.assert_allclose(total.com, sum(p.mass * p.com for p in parts) / total.mass)
    # inertia about any point is the sum of the parts' inertias about that point
    point = rng.normal(size=3)
    np.testing.assert_allclose(total.inertia_about(point),
                               sum(p.inertia_about(point) for p in parts), rtol=1e-12)


def test_combine_with_a_point_mass():
    a = MassProperties(2.0, np.zeros(3), np.zeros((3, 3)))
    b = Body(PointMass(2.0), placement=Placement(np.array([0, 0, 2.0]))).mass_properties()
    c = combine([a, b])
    np.testing.assert_allclose(c.com, [0, 0, 1])
    np.testing.assert_allclose(np.diag(c.inertia), [4.0, 4.0, 0.0])


@pytest.mark.parametrize(
    ("make", "message"),
    [(lambda: HollowCylinder(1.0, 0.02, 0.03), "wall = 0.03: must be ≤ outer_radius"),
     (lambda: HollowCylinder(-1.0, 0.02, 0.001), "length = -1.0"),
     (lambda: Annulus(0.3, 0.35, 0.04), "inner_radius = 0.35: must be < outer_radius"),
     (lambda: Cuboid(0.1, 0.0, 0.2), "ly = 0.0"),
     (lambda: SolidCylinder(0.1, float("nan")), "radius = nan"),
     (lambda: PointMass(-1.0), "mass = -1.0")],
)
def test_bad_dimensions_are_refused(make, message):
    with pytest.raises(ShapeError, match=message):
        make()


def test_mass_is_density_times_volume():
    tube = HollowCylinder(1.0, 0.02, 0.002)
    body = Body(tube, MATERIALS["aluminium"])
    assert body.mass() == pytest.approx(2700 * np.pi * (0.02**2 - 0.018**2))
