"""``/v1/models``: start a training job, list the models (valid and invalid), describe one,
promote one to its task's default. Training and promotion need the bearer token."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from pushlab.classifier.deps import JobsDep, RegistryDep, SettingsDep
from pushlab.classifier.guard import TokenDep, dataset_under
from pushlab.classifier.jobs import QueueFull
from pushlab.classifier.registry import ModelNotFound
from pushlab.classifier.routes.jobs import job_location
from pushlab.classifier.schemas import TrainRequest, errors

router = APIRouter(prefix="/v1/models", tags=["models"])


def _bad_field(field: str, msg: str) -> RequestValidationError:
    return RequestValidationError([{"loc": ("body", field), "msg": msg, "type": "value_error"}])


def _dataset(settings, field: str, given: str) -> str:
    from pushlab.analysis.dataset.store import TRIALS_DIR  # pyarrow: imported by the first job, not at start

    try:
        p = dataset_under(settings.data_root, given)
        ok = (p / TRIALS_DIR).is_dir()
    except (ValueError, OSError) as exc:
        raise _bad_field(field, str(exc)) from None
    if not ok:
        raise _bad_field(field, f"no dataset at {given!r} (expected a folder with {TRIALS_DIR}/ under the data root)")
    return str(p)


@router.post("", status_code=202, dependencies=[TokenDep], responses=errors(400, 401, 403, 413, 422, 429))
async def train_model(req: TrainRequest, jobs: JobsDep, settings: SettingsDep) -> JSONResponse:
    """Queue a training job (one runs at a time, in a worker process); poll ``/v1/jobs/{job_id}``."""
    dataset = _dataset(settings, "dataset", req.dataset)
    test = _dataset(settings, "test_dataset", req.test_dataset) if req.test_dataset is not None else None
    try:
        job = jobs.submit(req.task, dataset, test, req.ranking, req.promote)
    except QueueFull as exc:
        raise HTTPException(429, str(exc)) from None
    return JSONResponse(job | {"location": job_location(job["job_id"])}, status_code=202)


@router.get("")
async def list_models(registry: RegistryDep) -> dict:
    """The valid models, each task's promoted default, and what was skipped and why."""
    return {
        "defaults": registry.defaults(),
        "models": [
            {"id": m.id, "task": m.task, "created": m.created, "dataset_hash": m.dataset_hash,
             "accuracy": m.metrics.get("held_out", {}).get("accuracy")}
            for m in registry.models()
        ],
        "invalid": [{"id": k, "reason": v} for k, v in sorted(registry.invalid.items())],
    }


@router.get("/{model_id}", responses=errors(404, 422))
async def get_model(model_id: str, registry: RegistryDep) -> dict:
    try:
        return registry.by_id(model_id).info()
    except ModelNotFound:
        raise HTTPException(404, f"unknown model {model_id!r}") from None


@router.post("/{model_id}/promote", dependencies=[TokenDep], responses=errors(401, 403, 404, 422))
async def promote_model(model_id: str, registry: RegistryDep) -> dict:
    """Make a valid model its task's default (kept in the store's ``promoted.json``)."""
    try:
        m = registry.promote(model_id)
    except ModelNotFound:
        reason = registry.invalid.get(model_id)
        raise HTTPException(404, f"unknown model {model_id!r}" + (f" (invalid: {reason})" if reason else "")) from None
    return {"defaults": registry.defaults(), "promoted": m.id}
