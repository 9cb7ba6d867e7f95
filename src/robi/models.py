"""The one place that names every model.

Each model has a kind ("robi", "whipple", …) and a factory from a bicycle description. The CLI
and the web app offer what is registered here; a new model is one :func:`register_model` call
(see :mod:`robi.protocol` for what it implements).

>>> import robi
>>> model_of(robi.load("thesis-2006"), "whipple").kind
'whipple'
"""

from __future__ import annotations

from collections.abc import Callable

from robi.arm.model import RobiModel
from robi.bicycle import Bicycle
from robi.protocol import BicycleModel
from robi.whipple.model import WhippleModel

__all__ = ["kinds", "model_of", "register_model"]

_FACTORIES: dict[str, Callable[[Bicycle], BicycleModel]] = {
    "robi": RobiModel,
    "whipple": WhippleModel.from_bicycle,
}


def register_model(kind: str, factory: Callable[[Bicycle], BicycleModel]) -> None:
    """Make ``factory(bicycle)`` the model called ``kind`` (a short lower-case name)."""
    if not (kind.isidentifier() and kind.islower() and len(kind) <= 32):
        raise ValueError(f"kind = {kind!r}: allowed: a lower-case identifier of ≤ 32 letters")
    _FACTORIES[kind] = factory


def kinds() -> tuple[str, ...]:
    """Name the registered models."""
    return tuple(_FACTORIES)


def model_of(bicycle: Bicycle, kind: str = "robi") -> BicycleModel:
    """Build the model ``kind`` of a bicycle description.

    Parameters
    ----------
    bicycle : Bicycle
        The description (SI units).
    kind : str
        A registered model (:func:`kinds`).

    Returns
    -------
    BicycleModel
        The model.
    """
    try:
        factory = _FACTORIES[kind]
    except KeyError:
        raise ValueError(f"model = {kind!r}: allowed: {', '.join(_FACTORIES)}") from None
    return factory(bicycle)
