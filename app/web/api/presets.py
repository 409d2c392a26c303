"""GET /api/presets: the named designs, with their descriptions."""

from __future__ import annotations

from fastapi import APIRouter

from ...kinematics import DESCRIPTIONS, PRESETS


def presets() -> list[dict]:
    """Every preset: its name, one-line description and full design."""
    return [{"name": name, "description": DESCRIPTIONS[name], "design": design.as_dict()}
            for name, design in PRESETS.items()]


def build_router() -> APIRouter:
    router = APIRouter(tags=["designs"])
    router.add_api_route("/presets", presets, methods=["GET"], summary="The named designs")
    return router
