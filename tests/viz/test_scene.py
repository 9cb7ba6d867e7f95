"""The 3D scene's parts: what a viewer draws, named, on the links they move with."""

from __future__ import annotations

import numpy as np

import robi
from robi.viz.scene import LINK_LABELS, robi_scene, scene_parts


def test_a_links_only_bicycle_shows_labelled_bodies():
    parts = scene_parts(robi.load("thesis-2006"))
    ellipsoids = [p for p in parts if p["kind"] == "ellipsoid"]
    assert [p["name"] for p in ellipsoids] == list(LINK_LABELS)
    assert [p["link"] for p in ellipsoids] == [0, 1, 2]


def test_a_measured_rear_wheel_is_drawn_at_its_own_radius():
    """Meijaard's benchmark: rear wheel 0.3 m, front 0.35 m, each touching the ground."""
    from robi.whipple.measured import measured_bicycle

    rings = {p["name"]: p for p in scene_parts(measured_bicycle("Benchmark"))
             if p["kind"] == "ring"}
    for name, r in (("rear wheel", 0.3), ("front wheel", 0.35)):
        assert rings[name]["outer_radius"] == r
        assert np.reshape(rings[name]["pose"], (4, 4))[2, 3] == r  # its centre r above ground


def test_a_leaning_rider_is_drawn_in_two_parts_and_its_upper_body_tilts():
    bike = robi.load("robi-components").with_rider(mass=70.0, hinge={"stiffness": 300.0})
    parts = scene_parts(bike)
    rider = {p["name"]: p for p in parts if p["name"].startswith("rider")}
    assert set(rider) == {"rider (lower body)", "rider (upper body)"}
    assert rider["rider (lower body)"]["link"] == 0 and rider["rider (upper body)"]["link"] == 3
    # the two blocks stack into the rigid rider's block
    whole = next(p for p in scene_parts(robi.load("robi-components").with_rider(mass=70.0))
                 if p["name"] == "rider")
    heights = [rider[k]["size"][2] for k in ("rider (lower body)", "rider (upper body)")]
    assert sum(heights) == whole["size"][2]
    model = robi.RobiModel(bike)
    run = robi.simulate(model, t_end=0.5, omega0=40.0, rider_lean0=0.3)
    _, motions = robi_scene(bike, run, np.array([0]))
    M0, M3 = motions[0, 0], motions[0, 3]
    # at the start the frame is upright; the upper body is turned 0.3 rad about the roll axis
    R = M3[:3, :3] @ M0[:3, :3].T  # the upper body's turn, design axes
    assert abs(np.arccos((np.trace(R) - 1) / 2) - 0.3) < 1e-9
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    np.testing.assert_allclose(axis / np.linalg.norm(axis), [1.0, 0.0, 0.0], atol=1e-9)


def test_a_whipple_runs_upper_body_follows_its_mass_centre():
    """The scene's pose chain against the kernel's upper-body mass centre (the Kane derivation's
    own point), sample by sample, while the bicycle rolls, yaws and the rider leans."""
    from robi.viz.scene import whipple_scene
    from robi.whipple.model import WhippleModel
    from robi.whipple.simulate import simulate_whipple

    bike = robi.load("robi-components").with_rider(mass=70.0, hinge={"stiffness": 300.0})
    run = simulate_whipple(WhippleModel.from_bicycle(bike), t_end=2.0, speed=4.0, lean0=0.1,
                           rider_lean0=0.2, torques={"steer": 0.5})
    idx = np.arange(0, len(run.time), 20)
    parts, motions = whipple_scene(bike, run, idx)
    upper = next(p for p in parts if p["name"] == "rider (upper body)")
    assert upper["link"] == 4 and motions.shape[1] == 5
    centre = np.append(np.reshape(upper["pose"], (4, 4))[:3, 3], 1.0)  # block centre: its COM
    design = np.diag([1.0, -1.0, -1.0])  # Meijaard's ground axes → design axes
    for k, i in enumerate(idx):
        want = design @ [run.x_upper_body[i], run.y_upper_body[i], run.z_upper_body[i]]
        np.testing.assert_allclose((motions[k, 4] @ centre)[:3], want, atol=1e-9)
    assert np.abs(np.asarray(run.yaw)).max() > 0.05 and abs(run.rider_lean[idx[-1]]) > 1e-3


def test_the_arms_stretch_between_their_links_in_both_models():
    """A tie's two ends, moved by their own links, are as far apart as the run's arm length:
    the scene's links and points are the model's (ROBI's tree, the Whipple kernel's)."""
    from robi.viz.scene import robi_scene, scene_ties, whipple_scene
    from robi.whipple.model import WhippleModel
    from robi.whipple.simulate import simulate_whipple

    bike = robi.load("robi-components").with_rider(mass=70.0, hinge={
        "stiffness": 300.0, "arms": {"stiffness": 3000.0, "damping": 20.0}})
    assert scene_ties(robi.load("robi-components")) == []
    runs = {"whipple": simulate_whipple(WhippleModel.from_bicycle(bike), t_end=1.5, speed=4.0,
                                        lean0=0.1, rider_lean0=0.2, torques={"steer": 0.5}),
            "robi": robi.simulate(robi.RobiModel(bike), t_end=1.0, omega0=30.0, lean0=0.05,
                                  rider_lean0=0.2, torques={"steer": 0.5})}
    for kind, scene in (("whipple", whipple_scene), ("robi", robi_scene)):
        run = runs[kind]
        idx = np.arange(0, len(run.time), 10)
        _, motions = scene(bike, run, idx)
        ties = scene_ties(bike, kind)
        assert [t["name"] for t in ties] == ["right arm", "left arm"]
        for tie, name in zip(ties, ("arm_length_right", "arm_length_left"), strict=True):
            ends = [motions[:, end["link"]] @ np.append(end["point"], 1.0)
                    for end in (tie["from"], tie["to"])]
            length = np.linalg.norm(ends[0][:, :3] - ends[1][:, :3], axis=1)
            np.testing.assert_allclose(length, np.asarray(run[name])[idx], rtol=0, atol=1e-9)
            assert np.ptp(length) > 1e-3, (kind, name)  # the arm did stretch
