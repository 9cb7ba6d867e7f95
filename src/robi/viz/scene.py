"""The bicycle as a 3D scene: shapes placed in the design frame, and how each link moves in a run.

For a viewer (the web GUI's three.js view): :func:`scene_parts` lists every visible part — its
kind (``cylinder``, ``tube``, ``box``, ``ring``, ``sphere``, ``ellipsoid``), dimensions (m), the
link it belongs to (0 rear part with the rider, 1 front part, 2 front wheel) and its 4×4 pose at
rest in the design frame (x forward, y left, z up; row-major). :func:`link_motions` gives, per
sample, the 4×4 motion of each link, M_i(q) = T_i(q) T_i(0)⁻¹, so that a part's pose at q is
M_i(q) · pose at rest. A links-only bicycle (Table 2) is drawn as each link's ellipsoid of
gyration (the uniform solid ellipsoid with the link's mass and inertia) and two rings for the
wheels.
"""

from __future__ import annotations

import numpy as np

from robi.arm.model import RobiModel
from robi.bicycle import Bicycle
from robi.bicycle.bodies import Annulus, Cuboid, HollowCylinder, PointMass, SolidCylinder
from robi.bicycle.geometry import dh_frames_at_rest
from robi.models import entry, kinds, resolve
from robi.whipple import _kernel as whipple_kernel
from robi.whipple.model import WhippleModel

__all__ = ["link_motions", "robi_scene", "run_scene", "scene_parts", "scene_ties", "still_scene",
           "whipple_body_poses", "whipple_scene"]

_COLOURS = {"mild_steel": "#8a949e", "chromoly_steel": "#7d8b99", "aluminium": "#c7ccd1",
            "titanium": "#a8a29a", "carbon_fibre_composite": "#333a40", "wood": "#9c6b3c",
            "synthetic_rubber": "#2b2b2b", "rubber": "#2b2b2b", "rider": "#d9a066",
            "human_body": "#d9a066"}


def _pose(rotation: np.ndarray, position: np.ndarray) -> list[float]:
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = position
    return [float(v) for v in T.ravel()]


def _colour(material: str, link: int) -> str:
    return _COLOURS.get(material, ("#b5523b", "#3b7bb5", "#555555")[link])


def _ellipsoid_axes(mass: float, inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Give the semi-axes (m) and axes (columns) of the uniform ellipsoid of this inertia.

    About its centre: I_a = m (b² + c²) / 5 and so on.
    """
    w, V = np.linalg.eigh(inertia)
    total = w.sum() / 2
    semi = np.sqrt(np.maximum(5.0 / mass * (total - w), 1e-8))
    return semi, V


#: what a links-only bicycle's ellipsoids of gyration are called in the 3D view
LINK_LABELS = ("rear part (link 1)", "front part (link 2)", "front wheel (link 3)")


def scene_parts(bicycle: Bicycle) -> list[dict]:
    """Return the visible parts of ``bicycle`` (rider included), in the design frame at rest."""
    out: list[dict] = []
    for part in bicycle.parts():
        body, shape = part.body, part.body.shape
        material = body.material.name if body.material is not None else ""
        item = {"name": part.name, "link": part.link, "material": material,
                "colour": _colour(material, part.link),
                "pose": _pose(body.placement.rotation, body.placement.position)}
        if isinstance(shape, Annulus):
            item |= {"kind": "ring", "outer_radius": shape.outer_radius,
                     "inner_radius": shape.inner_radius, "length": shape.length}
        elif isinstance(shape, HollowCylinder):
            item |= {"kind": "tube", "radius": shape.outer_radius, "length": shape.length}
        elif isinstance(shape, SolidCylinder):
            item |= {"kind": "cylinder", "radius": shape.radius, "length": shape.length}
        elif isinstance(shape, Cuboid):
            item |= {"kind": "box", "size": [shape.lx, shape.ly, shape.lz]}
        elif isinstance(shape, PointMass):
            item |= {"kind": "sphere", "radius": 0.02}
        else:  # pragma: no cover - every shape of robi.bicycle.bodies is handled above
            continue
        out.append(item)
    frames = dh_frames_at_rest(bicycle.geometry)
    links_only = not out
    if links_only:  # ellipsoids of gyration and the two wheels
        R = bicycle.geometry.wheel_radius
        links = list(bicycle.links)
        if bicycle.has_rider_hinge:  # the rear part keeps the lower body; the upper body leans
            links[0] = bicycle.leaning_rider_links()[0]
        for i, link in enumerate(links):
            props = link.mass_properties()
            origin, axes = frames[i]
            com = origin + axes @ props.com
            semi, V = _ellipsoid_axes(props.mass, props.inertia)
            out.append({"name": LINK_LABELS[i], "link": i, "kind": "ellipsoid",
                        "radii": [float(v) for v in semi], "material": "",
                        "colour": _colour("", i), "pose": _pose(axes @ V, com)})
        for name, x, link, r in (("rear wheel", 0.0, 0, bicycle.rear_wheel_radius),
                                 ("front wheel", bicycle.geometry.wheelbase, 2, R)):
            rot = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # local z along y
            out.append({"name": name, "link": link, "kind": "ring", "outer_radius": r,
                        "inner_radius": r - 0.03, "length": 0.03, "material": "rubber",
                        "colour": _COLOURS["rubber"], "pose": _pose(rot, np.array([x, 0, r]))})
    if bicycle.rider is not None:
        parts = _rider_parts(bicycle)
        if links_only and bicycle.rider_body() is not None:  # the block is in link 1's ellipsoid
            parts = [p for p in parts if p["link"] == 3]  # but a leaning upper body is not
        out += parts
    return out


def _rider_parts(bicycle: Bicycle) -> list[dict]:
    """Draw the rider: its block (cuboid) or ellipsoid of gyration (Yeadon).

    A leaning rider's lower body is on link 0, its upper body on link 3 (the hip joint's).
    """
    colour = _COLOURS["rider"]
    names = ("rider (lower body)", "rider (upper body)")
    blocks = bicycle.rider_blocks()
    if blocks is not None:  # the block, cut at the hip
        return [{"name": name, "link": link, "kind": "box", "material": "rider",
                 "size": [b.shape.lx, b.shape.ly, b.shape.lz], "colour": colour,
                 "pose": _pose(b.placement.rotation, b.placement.position)}
                for name, link, b in zip(names, (0, 3), blocks, strict=True)]
    if bicycle.has_rider_hinge:  # its halves' ellipsoids of gyration
        out = []
        for name, link, props in zip(names, (0, 3), bicycle.rider_halves(), strict=True):
            semi, V = _ellipsoid_axes(props.mass, props.inertia)
            out.append({"name": name, "link": link, "kind": "ellipsoid", "material": "rider",
                        "radii": [float(v) for v in semi], "colour": colour,
                        "pose": _pose(V, props.com)})
        return out
    body = bicycle.rider_body()
    if body is not None:
        return [{"name": "rider", "link": 0, "kind": "box", "material": "rider",
                 "size": [body.shape.lx, body.shape.ly, body.shape.lz], "colour": colour,
                 "pose": _pose(body.placement.rotation, body.placement.position)}]
    props = bicycle.rider_mass_properties()  # a Yeadon human
    semi, V = _ellipsoid_axes(props.mass, props.inertia)
    return [{"name": "rider", "link": 0, "kind": "ellipsoid", "material": "rider",
             "radii": [float(v) for v in semi], "colour": colour, "pose": _pose(V, props.com)}]


def link_motions(model: RobiModel, q: np.ndarray) -> np.ndarray:
    """M_i(q) for samples q (m, n) (rad, the model's signs: steer positive to the right).

    Shape (m, n, 4, 4) for the model's n links (4 with a leaning rider), design frame, so that
    a part of link i at rest pose P sits at M_i(q) P.
    """
    q = model.to_chain(np.atleast_2d(np.asarray(q, float)))  # the DH chain's coordinates
    n = model.n
    frames = dh_frames_at_rest(model.bicycle.geometry)
    rest = model.reference.transforms(np.zeros(n))[1:]  # frames 1..n in frame 0
    # design frame ← frame 0, from frame 1 at rest: D_1 = B T_1(0)
    D1 = np.eye(4)
    D1[:3, :3], D1[:3, 3] = frames[0][1], frames[0][0]
    base = D1 @ np.linalg.inv(rest[0])
    inv_rest = [np.linalg.inv(base @ T) for T in rest]
    Ts = model.reference.transforms_at(q)[:, 1:]  # (m, n, 4, 4), every sample at once
    return base @ Ts @ np.stack(inv_rest)


# ---------------------------------------------------------------- the Whipple bicycle -------
_DESIGN = np.diag([1.0, -1.0, -1.0, 1.0])  # Meijaard's axes (y right, z down) ↔ design axes


def _rot(axis: int, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def whipple_body_poses(P: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Give the 4×4 poses (Meijaard's axes) of the bodies at Moore's coordinates q (8 or 9).

    Rear frame, rear wheel, front frame and front wheel, from Moore's lengths in the parameter
    vector P; with a leaning rider (q9, :data:`~robi.whipple._kernel.RIDER_PARAMETERS`) its
    upper body fifth, turned by q9 about the hinge axis.
    """
    rider = len(P) == len(whipple_kernel.RIDER_PARAMETERS)
    names = whipple_kernel.RIDER_PARAMETERS if rider else whipple_kernel.PARAMETERS
    p = dict(zip(names, P, strict=True))
    B = _rot(2, q[2]) @ _rot(0, q[3])
    C = B @ _rot(1, q[4])
    E = C @ _rot(2, q[6])
    do = np.array([q[0], q[1], 0.0]) - p["rR"] * B[:, 2]
    fo = do + p["d1"] * C[:, 0] + p["d2"] * C[:, 2] + p["d3"] * E[:, 0]
    bodies = [(C, do), (C @ _rot(1, q[5]), do), (E, fo), (E @ _rot(1, q[7]), fo)]
    if rider:  # G: the rear frame pitched back to the benchmark's axes; U turns about g1
        G = C @ _rot(1, -p["lam"])
        bodies.append((G @ _rot(0, q[8]), do + p["xu"] * G[:, 0] + (p["zh"] + p["rR"]) * G[:, 2]))
    out = np.zeros((len(bodies), 4, 4))
    for k, (R, o) in enumerate(bodies):
        out[k, :3, :3], out[k, :3, 3], out[k, 3, 3] = R, o, 1.0
    return out


def whipple_scene(bicycle: Bicycle, ds, idx: np.ndarray) -> tuple[list[dict], np.ndarray]:
    """Parts and per-frame motions (n, b, 4, 4) for a Whipple run of ``bicycle``.

    Bodies 0 rear frame (rider included), 1 rear wheel, 2 front frame, 3 front wheel, and a
    leaning rider's upper body 4 (tilting with the run's rider lean); design axes.
    """
    model = WhippleModel.from_bicycle(bicycle)
    leaning = model.n == 9 and "rider_lean" in ds
    parts = []
    for part in scene_parts(bicycle):
        body = {0: 0, 1: 2, 2: 3, 3: 4 if leaning else 0}[part["link"]]
        if part["link"] == 0 and part["name"].startswith("rear wheel"):
            body = 1
        parts.append({**part, "link": body})
    names = ["x_rear", "y_rear", "yaw", "lean", "pitch", "rear_wheel_angle", "steer",
             "front_wheel_angle"] + (["rider_lean"] if leaning else [])
    Q = np.column_stack([np.asarray(ds[n])[idx] for n in names])
    Q[:, [5, 7]] *= -1.0  # Moore's wheel angles turn negatively rolling forward
    P = model.P if leaning else model.P[: len(whipple_kernel.PARAMETERS)]
    rest = whipple_body_poses(P, np.append(model.configuration(), 0.0)[: Q.shape[1]])
    inv_rest = [np.linalg.inv(T) for T in rest]
    out = np.zeros((len(idx), len(rest), 4, 4))
    for k in range(len(idx)):
        poses = whipple_body_poses(P, Q[k])
        for b in range(len(rest)):
            out[k, b] = _DESIGN @ poses[b] @ inv_rest[b] @ _DESIGN
    return parts, out


# ---------------------------------------------------------------- any run --------------------
def robi_scene(bicycle: Bicycle, run, idx: np.ndarray) -> tuple[list[dict], np.ndarray]:
    """Parts and per-frame link motions (m, n, 4, 4) of a ROBI run of ``bicycle``.

    A leaning rider's upper body (link 3) tilts with the run's rider lean.
    """
    model = RobiModel(bicycle)
    names = ("lean", "steer", "wheel_angle", "rider_lean")[: model.n]
    q = np.column_stack([np.asarray(run[k])[idx] for k in names])
    return scene_parts(bicycle), link_motions(model, q)


def still_scene(bicycle: Bicycle, run, idx: np.ndarray) -> tuple[list[dict], np.ndarray]:
    """Return the scene of a model that has none of its own: the bicycle's parts, standing still."""
    parts = scene_parts(bicycle)
    n_links = 1 + max((p["link"] for p in parts), default=0)
    return parts, np.tile(np.eye(4), (len(idx), n_links, 1, 1))


def scene_ties(bicycle: Bicycle, kind: str = "robi") -> list[dict]:
    """Give what a viewer draws between two links: a leaning rider's arms.

    Each a line from a point on one link to a point on another (design frame at rest, m), to be
    moved with those links' motions: ``{"name", "from": {"link", "point"}, "to": {...}}``;
    none without arms, or for a model whose registry entry names no arm bodies
    (:attr:`robi.models.ModelEntry.arm_bodies`; an unregistered kind has none either).
    """
    bodies = entry(kind).arm_bodies if kind in kinds() else None
    if not bicycle.has_rider_arms or bodies is None:
        return []
    upper, front = bodies
    shoulder, grip = bicycle.rider_arm_points()
    mirror = np.array([1.0, -1.0, 1.0])
    return [{"name": f"{side} arm", "from": {"link": upper, "point": (shoulder * m).tolist()},
             "to": {"link": front, "point": (grip * m).tolist()}}
            for side, m in (("right", np.ones(3)), ("left", mirror))]


def run_scene(bicycle: Bicycle, run, idx: np.ndarray) -> tuple[list[dict], np.ndarray]:
    """Build the 3D scene of a run (parts, per-frame motions).

    By its model's scene (:attr:`robi.models.ModelEntry.scene`), else :func:`still_scene`.
    """
    kind = str(run.attrs.get("model", ""))
    scene = entry(kind).scene if kind in kinds() else None
    return resolve(scene or still_scene)(bicycle, run, idx)

