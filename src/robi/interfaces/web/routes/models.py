"""``GET /api/models``: the registry's entries (:mod:`robi.models`), the GUI's model list."""

from __future__ import annotations

from fastapi import APIRouter

from robi.interfaces.web.answers import ModelInfo

__all__ = ["router"]

router = APIRouter(tags=["models"])


@router.get("/api/models", response_model=list[ModelInfo])
async def models() -> list[dict]:
    """The registered models (robi.models), the GUI's model list.

    Each: kind, title, start field and units, what it can do, its figure layout and whether
    it has a 3D scene.
    """
    from robi.models import entries

    return [e.describe() for e in entries()]
