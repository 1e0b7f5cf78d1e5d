"""``/v1/jobs/{job_id}``: the state of a training job (started by ``POST /v1/models``)."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException

from pushlab.classifier.deps import JobsDep
from pushlab.classifier.schemas import errors

PREFIX = "/v1/jobs"

router = APIRouter(prefix=PREFIX, tags=["models"])


def job_location(job_id: str) -> str:
    return f"{PREFIX}/{job_id}"


@router.get("/{job_id}", responses=errors(404, 422))
async def get_job(job_id: str, jobs: JobsDep) -> dict:
    job = jobs.get(job_id)
    if job is None:
        raise HTTPException(404, f"unknown job {job_id!r}")
    return job
