"""FastAPI application factory: one router per resource under ``/api/v1``."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

from app import jobs
from app.api import errors
from app.api.hosts import TrustedHostMiddleware, trusted_names
from app.api.limits import BodyLimit
from app.api.routers import designs as designs_router
from app.api.routers import hardware as hardware_router
from app.api.routers import robots as robots_router
from app.designs import DesignStore, database_url
from app.settings import Settings

STATIC_DIR = Path(__file__).resolve().parents[2] / "static"


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    api = FastAPI(
        title="ParoLab API",
        version="1.0",
        description="Kinematics of parallel robots (Peidró 2018) for scripts and headless tests.",
    )
    api.state.settings = settings
    api.add_middleware(TrustedHostMiddleware, trusted=trusted_names(settings))

    errors.install(api)
    api.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)

    # before the robots router: its catch-all POST /robots/{kind}/{verb} would shadow
    # /robots/{kind}/workspace
    jobs.install(api, settings)
    api.include_router(robots_router.router, prefix="/api/v1")
    hardware_router.install(api, settings)
    store = DesignStore(database_url(settings.database_url, settings.data_dir), settings.max_designs)
    designs_router.install(api, store)

    @api.get("/", response_class=HTMLResponse, include_in_schema=False)
    def landing(request: Request) -> HTMLResponse:
        from robots import REGISTRY

        # The lab runs on its own port of the host the visitor reached us by (so the link
        # works behind Docker's 0.0.0.0 bind and from other machines of a teaching lab).
        host = request.url.hostname or settings.host
        lab = settings.lab_url or f"http://{host}:{settings.lab_port}"
        items = "\n".join(
            f"<li><b>{r.name}</b> <code>{r.kind}</code> &middot; joints {', '.join(r.joint_names)}</li>"
            for r in REGISTRY.values()
        )
        html = (STATIC_DIR / "index.html").read_text()
        return HTMLResponse(html.replace("{{ROBOTS}}", items).replace("{{LAB_URL}}", lab))

    api.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")
    return api
