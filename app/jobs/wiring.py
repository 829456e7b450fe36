"""Mounting the jobs on the FastAPI app."""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.jobs.manager import JobManager

if TYPE_CHECKING:
    from fastapi import FastAPI

    from app.settings import Settings


def install(api: FastAPI, settings: Settings, manager: JobManager | None = None) -> JobManager:
    """Create the manager (no cluster yet: it starts on the first job, or at launch when
    ``python -m app`` calls :meth:`JobManager.start_in_background`) and mount the routers;
    the app's lifespan closes ``api.state.jobs`` on shutdown."""
    from app.api.routers import jobs as jobs_router
    from app.dask_tls import remote_security

    security = (
        remote_security(settings.dask_scheduler, settings.dask_tls) if settings.dask_scheduler else None
    )
    jobs = manager or JobManager(
        settings.dask_scheduler,
        security=security,
        max_per_client=settings.max_jobs_per_client,
        max_total=settings.max_jobs_total,
        results_budget_bytes=settings.results_memory_bytes,
        data_dir=settings.data_dir,
    )
    api.state.jobs = jobs
    api.include_router(jobs_router.router, prefix="/api/v1")
    api.include_router(jobs_router.robot_router, prefix="/api/v1")
