"""What the routes depend on, resolved per request from the app's state (set by ``create_app``).

The dependencies are ``async``: FastAPI runs a sync dependency in its thread pool, which would
cost the hot classify path a thread hop per request.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from pushlab.classifier.jobs import TrainingJobs
from pushlab.classifier.metrics import ServiceMetrics
from pushlab.classifier.registry import ModelRegistry
from pushlab.classifier.settings import Settings


async def get_registry(request: Request) -> ModelRegistry:
    return request.app.state.registry


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_metrics(request: Request) -> ServiceMetrics:
    return request.app.state.metrics


async def get_jobs(request: Request) -> TrainingJobs:
    return request.app.state.jobs


RegistryDep = Annotated[ModelRegistry, Depends(get_registry)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
MetricsDep = Annotated[ServiceMetrics, Depends(get_metrics)]
JobsDep = Annotated[TrainingJobs, Depends(get_jobs)]
