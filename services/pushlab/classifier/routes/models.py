"""``/v1/models``: start a training job, list the models, describe one."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, HTTPException
from fastapi.responses import JSONResponse

from pushlab.classifier.deps import JobsDep, RegistryDep
from pushlab.classifier.registry import ModelNotFound
from pushlab.classifier.routes.jobs import job_location
from pushlab.classifier.schemas import TrainRequest

router = APIRouter(prefix="/v1/models", tags=["models"])


@router.post("", status_code=202)
async def train_model(req: TrainRequest, jobs: JobsDep) -> JSONResponse:
    """Start a training job in a worker process; poll ``/v1/jobs/{job_id}``."""
    from pushlab.analysis.dataset.store import TRIALS_DIR  # pyarrow: imported by the first job, not at start

    for p in (req.dataset, req.test_dataset):
        if p is not None and not (Path(p) / TRIALS_DIR).is_dir():
            raise HTTPException(422, f"no dataset at {p!r} (expected a folder with {TRIALS_DIR}/)")
    job = jobs.submit(req.task, req.dataset, req.test_dataset, req.ranking)
    return JSONResponse(job | {"location": job_location(job["job_id"])}, status_code=202)


@router.get("")
async def list_models(registry: RegistryDep) -> dict:
    return {
        "defaults": registry.defaults(),
        "models": [
            {"id": m.id, "task": m.task, "created": m.created, "dataset_hash": m.dataset_hash,
             "accuracy": m.metrics.get("held_out", {}).get("accuracy")}
            for m in registry.models()
        ],
    }


@router.get("/{model_id}")
async def get_model(model_id: str, registry: RegistryDep) -> dict:
    try:
        return registry.by_id(model_id).info()
    except ModelNotFound:
        raise HTTPException(404, f"unknown model {model_id!r}") from None
