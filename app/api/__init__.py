"""FastAPI application factory: one router per resource under ``/api/v1``."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import AsyncExitStack, asynccontextmanager
from importlib.resources import files
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.openapi.docs import get_redoc_html
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline

from app import jobs
from app.api import errors
from app.api.hosts import TrustedHostMiddleware, trusted_names
from app.api.limits import BodyLimit
from app.api.routers import classroom as classroom_router
from app.api.routers import designs as designs_router
from app.api.routers import dynamics as dynamics_router
from app.api.routers import hardware as hardware_router
from app.api.routers import planning as planning_router
from app.api.routers import robots as robots_router
from app.designs import DesignStore, database_url
from app.settings import Settings

#: the landing page's files: the checkout's static/, installed as the package ``app.static``
STATIC_DIR = Path(str(files("app.static")))
#: where fastapi-offline's Swagger UI and ReDoc files are mounted
DOCS_STATIC = "/static-docs"


@asynccontextmanager
async def _lifespan(api: FastAPI) -> AsyncIterator[None]:
    """On shutdown stop the hardware links, then the workspace jobs' cluster (the manager is
    looked up at shutdown: tests may swap it). The app's only start/stop hook: Starlette runs
    no ``add_event_handler`` handlers once a lifespan is given, so new ones join the stack."""
    from starlette.concurrency import run_in_threadpool

    async with AsyncExitStack() as stack:
        stack.push_async_callback(lambda: run_in_threadpool(api.state.jobs.close))
        stack.callback(api.state.hardware.close)
        yield


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    # /docs and /redoc load Swagger UI and ReDoc from the fastapi-offline package (no CDN:
    # a classroom network may have no internet)
    api = FastAPIOffline(
        favicon_url="/favicon.ico",
        static_url=DOCS_STATIC,
        redoc_url=None,  # ours below: the same page without ReDoc's logo from its CDN
        title="ParoLab API",
        version="1.0",
        description="Kinematics of parallel robots (Peidró 2018) for scripts and headless tests.",
        lifespan=_lifespan,
    )
    api.state.settings = settings
    api.add_middleware(TrustedHostMiddleware, trusted=trusted_names(settings))

    errors.install(api)
    api.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)

    api.include_router(dynamics_router.router, prefix="/api/v1")  # before the catch-all, too
    # before the robots router: its catch-all POST /robots/{kind}/{verb} would shadow
    # /robots/{kind}/workspace
    jobs.install(api, settings)
    api.include_router(planning_router.router, prefix="/api/v1")
    api.include_router(robots_router.router, prefix="/api/v1")
    hardware_router.install(api, settings)
    store = DesignStore(database_url(settings.database_url, settings.data_dir), settings.max_designs)
    designs_router.install(api, store)
    classroom_router.install(api, settings)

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

    @api.get("/redoc", include_in_schema=False)
    def redoc() -> HTMLResponse:
        page = get_redoc_html(
            openapi_url=api.openapi_url or "/openapi.json",
            title=f"{api.title} - ReDoc",
            redoc_js_url=f"{DOCS_STATIC}/redoc.standalone.js",
            redoc_favicon_url="/favicon.ico",
            with_google_fonts=False,
        )
        # ReDoc's footer shows a logo from cdn.redoc.ly: images from this server only
        page.headers["Content-Security-Policy"] = "img-src 'self' data:"
        return page

    @api.get("/favicon.ico", include_in_schema=False)
    def favicon() -> FileResponse:
        return FileResponse(STATIC_DIR / "favicon.svg", media_type="image/svg+xml")

    api.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")
    return api
