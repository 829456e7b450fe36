"""``/designs``: saved lab states (create, read, list, update, delete, export, import).

Creating a design answers its id and an edit key, shown once; ``PUT`` and ``DELETE`` need
that key in the ``X-Design-Key`` header (403 otherwise), so a classmate can open a shared
design but not overwrite it. Routes are plain ``def``: validation runs FK/IK, and the
database calls block, so FastAPI runs them in its thread pool.
"""

from __future__ import annotations

import logging
from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, FastAPI, Header, HTTPException, Query, Request, Response
from fastapi.responses import JSONResponse, RedirectResponse
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy.exc import SQLAlchemyError

from app.designs import (
    DesignBody,
    DesignNotFound,
    DesignRecord,
    DesignStore,
    StoreFull,
    View,
    WrongKey,
    lab_share_url,
    validate_design,
)

log = logging.getLogger("parolab.designs")
router = APIRouter(prefix="/designs", tags=["designs"])
#: ``format`` of an exported design file
EXPORT_FORMAT = "parolab-design"


class DesignOut(BaseModel):
    id: str
    title: str
    kind: str
    geometry: dict[str, Any] = Field(..., description="the full geometry")
    joints: dict[str, float]
    assembly_mode: int
    working_mode: int
    pose: dict[str, Any] = Field(..., description="the pose of the chosen assembly mode (real part)")
    view: View | None
    workspace: dict[str, Any] | None
    public: bool
    created: datetime
    updated: datetime
    share: str = Field(..., description="path of the share link on this server: opens the lab in this state")


class DesignCreated(DesignOut):
    edit_key: str = Field(..., description="send as X-Design-Key to update or delete; shown only once")


class DesignSummary(BaseModel):
    id: str
    title: str
    kind: str
    public: bool
    created: datetime
    updated: datetime


class DesignExport(BaseModel):
    """A design as a file: what ``POST /designs/import`` takes back."""

    model_config = ConfigDict(extra="forbid")
    format: Literal["parolab-design"]
    version: Literal[1]
    design: DesignBody


def get_store(request: Request) -> DesignStore:
    return request.app.state.designs


StoreDep = Annotated[DesignStore, Depends(get_store)]
KeyHeader = Annotated[str, Header(alias="X-Design-Key", description="the edit key from creation")]


def _out(rec: DesignRecord) -> dict[str, Any]:
    times = {"created": _time(rec.created), "updated": _time(rec.updated)}
    return {**rec.design, "id": rec.id, **times, "share": f"/d/{rec.id}"}


def _time(t: float) -> datetime:
    return datetime.fromtimestamp(t, UTC)


def _found(store: DesignStore, design_id: str) -> DesignRecord:
    try:
        return store.get(design_id)
    except DesignNotFound:
        raise HTTPException(404, f"no design {design_id!r}") from None


def _create(store: DesignStore, body: DesignBody) -> dict[str, Any]:
    try:
        rec, key = store.create(validate_design(body))
    except StoreFull as exc:
        raise HTTPException(507, f"{exc}; delete some first") from None
    return {**_out(rec), "edit_key": key}


@router.post("", status_code=201, response_model=DesignCreated)
def create_design(store: StoreDep, body: DesignBody) -> dict[str, Any]:
    return _create(store, body)


@router.get("", response_model=list[DesignSummary])
def list_designs(
    store: StoreDep,
    kind: Annotated[str | None, Query(max_length=32, description="only this robot kind")] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> list[dict[str, Any]]:
    """The public designs, the most recently updated first (private ones open by id only)."""
    rows = store.list(public_only=True, kind=kind, limit=limit, offset=offset)
    return [{**r, "created": _time(r["created"]), "updated": _time(r["updated"])} for r in rows]


@router.post("/import", status_code=201, response_model=DesignCreated)
def import_design(store: StoreDep, doc: DesignExport) -> dict[str, Any]:
    """A new design (new id and edit key) from an exported file."""
    return _create(store, doc.design)


@router.get("/{design_id}", response_model=DesignOut)
def read_design(store: StoreDep, design_id: str) -> dict[str, Any]:
    return _out(_found(store, design_id))


@router.get("/{design_id}/export", response_model=DesignExport)
def export_design(store: StoreDep, design_id: str) -> JSONResponse:
    rec = _found(store, design_id)
    body = {k: rec.design[k] for k in DesignBody.model_fields}
    doc = DesignExport.model_validate({"format": EXPORT_FORMAT, "version": 1, "design": body})
    return JSONResponse(
        doc.model_dump(mode="json"),
        headers={"Content-Disposition": f'attachment; filename="parolab-design-{rec.id}.json"'},
    )


@router.put("/{design_id}", response_model=DesignOut)
def update_design(store: StoreDep, design_id: str, body: DesignBody, key: KeyHeader) -> dict[str, Any]:
    design = validate_design(body)
    try:
        return _out(store.update(design_id, key, design))
    except DesignNotFound:
        raise HTTPException(404, f"no design {design_id!r}") from None
    except WrongKey:
        raise HTTPException(403, "X-Design-Key is not this design's edit key") from None


@router.delete("/{design_id}", status_code=204, response_class=Response)
def delete_design(store: StoreDep, design_id: str, key: KeyHeader) -> Response:
    try:
        store.delete(design_id, key)
    except DesignNotFound:
        raise HTTPException(404, f"no design {design_id!r}") from None
    except WrongKey:
        raise HTTPException(403, "X-Design-Key is not this design's edit key") from None
    return Response(status_code=204)


def lab_url(request: Request) -> str:
    """The lab's URL as the visitor reaches this server (``--lab-url`` when configured)."""
    settings = request.app.state.settings
    host = request.url.hostname or settings.host
    return settings.lab_url or f"http://{host}:{settings.lab_port}"


share_router = APIRouter(tags=["designs"])


@share_router.get("/d/{design_id}", status_code=307, response_class=RedirectResponse)
def open_shared_design(store: StoreDep, request: Request, design_id: str) -> RedirectResponse:
    """The share link: a redirect to the lab, which opens the design in the new tab."""
    rec = _found(store, design_id)
    return RedirectResponse(lab_share_url(lab_url(request), rec.id), status_code=307)


def install(api: FastAPI, store: DesignStore) -> None:
    api.state.designs = store
    api.include_router(router, prefix="/api/v1")
    api.include_router(share_router)

    @api.exception_handler(SQLAlchemyError)
    async def _database_down(_request: Request, exc: SQLAlchemyError) -> JSONResponse:
        log.error("design database error: %s", exc)
        return JSONResponse({"detail": "the design database is unavailable; try again"}, status_code=503)
