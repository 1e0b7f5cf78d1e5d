"""Probes: ``/livez`` (the process answers) and ``/readyz`` (a model is promoted; 503 until then)."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response
from pydantic import BaseModel

from pushlab.classifier.deps import RegistryDep
from pushlab.classifier.responses import json_response

router = APIRouter(tags=["health"])


class ReadyBody(BaseModel):
    ready: bool
    models: dict[str, str]  # task -> its promoted model


@router.get("/livez")
async def livez() -> dict:
    return {"status": "ok"}


@router.get("/readyz", responses={200: {"model": ReadyBody},
                                  503: {"model": ReadyBody, "description": "no model is promoted yet"}})
async def readyz(registry: RegistryDep) -> Response:
    ok = registry.ready
    return json_response({"ready": ok, "models": registry.defaults()}, 200 if ok else 503)
