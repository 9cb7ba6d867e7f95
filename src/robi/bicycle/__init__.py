"""The bicycle as a description, apart from every model that computes with it.

``bodies`` (shapes with closed-form inertia, materials, placements), ``geometry`` (the frame
geometry and the DH frames at rest), ``parts`` (Table 1's components placed on the frame, the
rider), ``rider`` (a rider that leans on a hip hinge), ``description`` (the pydantic
:class:`Bicycle`, TOML files, presets, JSON Schema). No numba here: a description is checked
and converted, never integrated.
"""

from robi.bicycle.description import (
    Bicycle,
    BicycleError,
    Components,
    FrameGeometry,
    Geometry,
    LinkInertia,
    Rider,
    bicycle_json_schema,
    list_presets,
    load,
    save,
)

__all__ = ["Bicycle", "BicycleError", "Components", "FrameGeometry", "Geometry", "LinkInertia",
           "Rider", "bicycle_json_schema", "list_presets", "load", "save"]
