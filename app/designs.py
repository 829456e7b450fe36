"""Saved designs: what a design holds, how it is validated, and where it is stored.

A design is one lab state a student can save, share and reopen: the robot ``kind``, its full
geometry, one joint configuration, the chosen assembly mode (an index into the FK solutions
at those joints, in the order ``POST /robots/{kind}/fk`` lists them) and working mode (an
index into the IK solutions of that pose), the camera view and, optionally, the parameters
of a workspace job. :func:`validate_design` checks it with the same robot checks as FK
(``robot.geometry``, ``robot.parse_joints``) and the workspace job planner, and returns the
normalised JSON that is stored.

:class:`DesignStore` keeps designs in SQL through SQLAlchemy Core: SQLite by default (a file
under the data directory, WAL journal, ``synchronous=FULL``: a commit that returned is on
disk, so a killed server loses nothing it acknowledged), or PostgreSQL given a
``postgresql://`` URL. The schema carries a version number in table ``parolab_schema``;
opening a database applies the missing :data:`MIGRATIONS` in one transaction (under a lock,
so two servers starting at once migrate once) and refuses a database written by a newer
ParoLab.

A share link opens the lab with viser's ``?websocket=`` parameter pointing at
``/design/<id>`` on the lab port (:func:`lab_share_url`); the lab server reads the id back
from the websocket request path (:func:`design_id_from_ws_path`).
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import quote

import numpy as np
import sqlalchemy as sa
from pydantic import BaseModel, ConfigDict, Field, field_validator

import robots
from kinematics import FieldError

#: the schema version this code writes; a database at a higher version is refused
SCHEMA_VERSION = 1
#: file name of the SQLite database inside the data directory
SQLITE_FILE = "designs.sqlite3"
#: characters of a design id (``secrets.token_urlsafe``: 6 bytes -> 8 characters)
ID_BYTES = 6
#: execution option of connections that only read (SQLite: a deferred transaction)
READ_ONLY = "parolab_read_only"
#: camera coordinates beyond this (in metres) are refused
MAX_VIEW_COORD = 1e4


# ----------------------------------------------------------------------------- the design


class _Model(BaseModel):
    model_config = ConfigDict(allow_inf_nan=False, extra="forbid")


Vec3 = tuple[float, float, float]


class View(_Model):
    """The lab camera: where it is, where it looks and which way is up (world metres)."""

    position: Vec3
    look_at: Vec3
    up: Vec3 = (0.0, 0.0, 1.0)

    @field_validator("position", "look_at", "up")
    @classmethod
    def _bounded(cls, v: Vec3) -> Vec3:
        if max(abs(c) for c in v) > MAX_VIEW_COORD:
            raise ValueError(f"coordinates must lie within ±{MAX_VIEW_COORD:g} m")
        return v


class DesignBody(_Model):
    """What a student saves (``POST``/``PUT /api/v1/designs``)."""

    title: str = Field(..., min_length=1, max_length=120)
    kind: str = Field(..., description="robot kind, e.g. 2rpr-pr", max_length=32)
    geometry: dict[str, Any] | None = Field(None, description="overrides of the default design")
    joints: dict[str, float] = Field(..., description="one joint configuration {name: number}")
    assembly_mode: int = Field(0, ge=0, description="index into the FK solutions at these joints")
    working_mode: int = Field(0, ge=0, description="index into the IK solutions of that pose")
    view: View | None = None
    workspace: dict[str, Any] | None = Field(
        None, description="a workspace job body (POST /robots/{kind}/workspace) without geometry"
    )
    public: bool = Field(True, description="listed on the landing page; private designs open by id")

    @field_validator("title")
    @classmethod
    def _title(cls, v: str) -> str:
        v = " ".join(v.split())
        if not v:
            raise ValueError("the title must not be blank")
        return v


def validate_design(body: DesignBody) -> dict[str, Any]:
    """The stored JSON of ``body``: the full geometry, the joints, the modes checked against
    the FK/IK solutions there, and ``pose`` (the real part of the chosen assembly mode, so
    the lab can reselect it by position). FieldError names the offending field."""
    try:
        robot = robots.get(body.kind)
    except KeyError:
        raise FieldError("kind", f"unknown robot {body.kind!r}; known: {sorted(robots.REGISTRY)}") from None
    g = robot.geometry(body.geometry)
    q = robot.parse_joints(body.joints)
    sols = robot.fk(g, q)
    if body.assembly_mode >= sols.count:
        raise FieldError(
            "assembly_mode",
            f"{robot.kind} has {sols.count} FK solutions at these joints (0..{sols.count - 1})",
        )
    x = np.real(sols.pose[body.assembly_mode])
    w = robot.ik(g, x).joints.shape[-2]
    if body.working_mode >= w:
        raise FieldError("working_mode", f"{robot.kind} has {w} IK solutions at this pose (0..{w - 1})")
    geometry = robots.geometry_to_dict(g)
    workspace = None if body.workspace is None else _check_workspace(robot.kind, body.workspace, geometry)
    return {
        "title": body.title,
        "kind": robot.kind,
        "geometry": geometry,
        "joints": robot.joints_dict(q),
        "assembly_mode": body.assembly_mode,
        "working_mode": body.working_mode,
        "pose": robot.pose_dict(x),
        "view": None if body.view is None else body.view.model_dump(mode="json"),
        "workspace": workspace,
        "public": body.public,
    }


def _check_workspace(kind: str, workspace: dict[str, Any], geometry: dict[str, Any]) -> dict[str, Any]:
    """The workspace job body checked as ``POST /robots/{kind}/workspace`` checks it, without
    its geometry (the design's is used); FieldError names ``workspace.<field>``."""
    from app.api.routers.jobs import WorkspaceRequest  # the job body's own schema
    from app.jobs import plan_workspace

    if "geometry" in workspace:
        raise FieldError("workspace.geometry", "the design's geometry is used; leave it out")
    try:
        req = WorkspaceRequest.model_validate({**workspace, "geometry": geometry})
        plan_workspace(kind, req.model_dump(exclude_none=True))
    except FieldError as exc:
        raise FieldError(f"workspace.{exc.field}", exc.message) from None
    except ValueError as exc:  # pydantic's ValidationError
        errors = getattr(exc, "errors", None)
        first: dict[str, Any] = errors()[0] if callable(errors) else {"loc": (), "msg": str(exc)}
        loc = ".".join(str(p) for p in first["loc"])
        raise FieldError(f"workspace.{loc}" if loc else "workspace", first["msg"]) from None
    return req.model_dump(mode="json", exclude_none=True, exclude={"geometry"})


# ----------------------------------------------------------------------------- share links

#: websocket path of a lab tab opened from a share link: ``/design/<id>``
SHARE_WS_PREFIX = "/design/"


def lab_share_url(lab_url: str, design_id: str) -> str:
    """The lab page that opens design ``design_id``: viser's client connects to the
    websocket URL in its ``?websocket=`` parameter, so the lab server reads the design id
    from the websocket request path (:func:`design_id_from_ws_path`)."""
    base = lab_url.rstrip("/")
    ws = (
        "wss://" + base[len("https://") :]
        if base.startswith("https://")
        else "ws://" + base.split("://", 1)[-1]
    )
    return f"{base}/?websocket={quote(ws + SHARE_WS_PREFIX + design_id, safe='')}"


def design_id_from_ws_path(path: str) -> str | None:
    """The design id of a lab websocket opened from a share link (None for a plain tab)."""
    path = path.partition("?")[0]
    if not path.startswith(SHARE_WS_PREFIX):
        return None
    design_id = path[len(SHARE_WS_PREFIX) :].strip("/")
    return design_id if design_id and all(c.isalnum() or c in "-_" for c in design_id) else None


# ----------------------------------------------------------------------------- the store


class DesignNotFound(KeyError):
    """No design has this id."""


class WrongKey(PermissionError):
    """The edit key does not match the design's."""


class StoreFull(RuntimeError):
    """The store holds its maximum number of designs."""


@dataclass(frozen=True)
class DesignRecord:
    id: str
    design: dict[str, Any]
    created: float
    updated: float


metadata = sa.MetaData()
schema_table = sa.Table("parolab_schema", metadata, sa.Column("version", sa.Integer, nullable=False))
designs_table = sa.Table(
    "designs",
    metadata,
    sa.Column("id", sa.String(16), primary_key=True),
    sa.Column("title", sa.String(120), nullable=False),
    sa.Column("kind", sa.String(32), nullable=False),
    sa.Column("public", sa.Boolean, nullable=False),
    #: the validated design (:func:`validate_design`) as JSON text
    sa.Column("body", sa.Text, nullable=False),
    #: sha256 of the edit key handed out once on creation
    sa.Column("key_hash", sa.String(64), nullable=False),
    sa.Column("created", sa.Float, nullable=False),
    sa.Column("updated", sa.Float, nullable=False),
    sa.Index("designs_public_updated", "public", "updated"),
)


def _v1(conn: sa.Connection) -> None:
    designs_table.create(conn)


#: ``MIGRATIONS[v]`` brings a database from version ``v - 1`` to ``v``. Version 1 is the
#: current schema; a later change freezes v1's DDL here and appends its own step.
MIGRATIONS: dict[int, Callable[[sa.Connection], None]] = {1: _v1}


def default_data_dir() -> Path:
    """The per-user data directory (platformdirs; XDG's ``~/.local/share`` without it)."""
    try:
        import platformdirs
    except ImportError:
        base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
        return Path(base) / "parolab"
    return Path(platformdirs.user_data_dir("parolab", appauthor=False))


def database_url(database: str | None, data_dir: str | None) -> str:
    """SQLAlchemy URL: ``database`` (``postgresql://`` uses psycopg 3), else the SQLite file
    in ``data_dir`` (the per-user directory when None)."""
    if database:
        for prefix in ("postgresql://", "postgres://"):
            if database.startswith(prefix):
                return "postgresql+psycopg://" + database[len(prefix) :]
        return database
    folder = Path(data_dir) if data_dir else default_data_dir()
    return f"sqlite:///{folder / SQLITE_FILE}"


class DesignStore:
    """Designs in SQL. Thread-safe; the database is opened (and migrated) on first use or by
    :meth:`open`, so servers that never touch designs create no file."""

    def __init__(self, url: str, max_designs: int = 100_000) -> None:
        self.url = url
        self.max_designs = max_designs
        self._engine: sa.Engine | None = None
        self._lock = threading.Lock()

    @property
    def engine(self) -> sa.Engine:
        if self._engine is None:
            self.open()
        assert self._engine is not None
        return self._engine

    def open(self) -> None:
        """Connect and migrate; ValueError (a clear message) when that is impossible."""
        with self._lock:
            if self._engine is not None:
                return
            engine = self._connect()
            try:
                self._migrate(engine)
            except BaseException:
                engine.dispose()
                raise
            self._engine = engine

    def close(self) -> None:
        with self._lock:
            if self._engine is not None:
                self._engine.dispose()
                self._engine = None

    def _connect(self) -> sa.Engine:
        url = sa.make_url(self.url)
        if url.get_backend_name() == "sqlite":
            return _sqlite_engine(url)
        return sa.create_engine(url, pool_pre_ping=True)

    def _migrate(self, engine: sa.Engine) -> None:
        with engine.begin() as conn:
            if conn.dialect.name == "postgresql":  # one migrating server at a time
                conn.execute(sa.text("SELECT pg_advisory_xact_lock(7046254)"))
            schema_table.create(conn, checkfirst=True)
            version = conn.execute(sa.select(sa.func.max(schema_table.c.version))).scalar() or 0
            if version > SCHEMA_VERSION:
                raise ValueError(
                    f"the design database {engine.url.render_as_string(hide_password=True)} has schema "
                    f"version {version}, newer than this ParoLab's {SCHEMA_VERSION}; upgrade ParoLab"
                )
            for v in range(version + 1, SCHEMA_VERSION + 1):
                MIGRATIONS[v](conn)
            if version < SCHEMA_VERSION:
                conn.execute(schema_table.delete())
                conn.execute(schema_table.insert().values(version=SCHEMA_VERSION))

    def schema_version(self) -> int:
        with self._reader() as conn:
            return int(conn.execute(sa.select(sa.func.max(schema_table.c.version))).scalar() or 0)

    def _reader(self) -> sa.Connection:
        return self.engine.connect().execution_options(**{READ_ONLY: True})

    # -- designs ---------------------------------------------------------------------

    def create(self, design: dict[str, Any]) -> tuple[DesignRecord, str]:
        """Store a validated design under a new id; returns it and its edit key (shown once)."""
        key = secrets.token_urlsafe(18)
        now = time.time()
        for _ in range(8):  # 48-bit ids: a collision is rare; retry with a fresh id
            design_id = secrets.token_urlsafe(ID_BYTES)
            try:
                with self.engine.begin() as conn:
                    # exact on SQLite (the write lock is held); on PostgreSQL concurrent
                    # saves may pass the cap by a few
                    count = conn.execute(sa.select(sa.func.count()).select_from(designs_table)).scalar_one()
                    if count >= self.max_designs:
                        raise StoreFull(f"the server holds its maximum of {self.max_designs} designs")
                    conn.execute(
                        designs_table.insert().values(
                            id=design_id, **_columns(design), key_hash=_hash(key), created=now, updated=now
                        )
                    )
            except sa.exc.IntegrityError:
                continue
            return DesignRecord(design_id, design, now, now), key
        raise RuntimeError("could not draw a free design id")

    def get(self, design_id: str) -> DesignRecord:
        with self._reader() as conn:
            row = conn.execute(sa.select(designs_table).where(designs_table.c.id == design_id)).first()
        if row is None:
            raise DesignNotFound(design_id)
        return DesignRecord(row.id, json.loads(row.body), row.created, row.updated)

    def list(
        self, *, public_only: bool = True, kind: str | None = None, limit: int = 100, offset: int = 0
    ) -> list[dict[str, Any]]:
        """Summaries ``(id, title, kind, public, updated)``, the most recently updated first."""
        t = designs_table
        query = sa.select(t.c.id, t.c.title, t.c.kind, t.c.public, t.c.created, t.c.updated)
        if public_only:
            query = query.where(t.c.public.is_(True))
        if kind is not None:
            query = query.where(t.c.kind == kind)
        query = query.order_by(t.c.updated.desc(), t.c.id).limit(limit).offset(offset)
        with self._reader() as conn:
            return [row._asdict() for row in conn.execute(query)]

    def update(self, design_id: str, key: str, design: dict[str, Any]) -> DesignRecord:
        now = time.time()
        with self.engine.begin() as conn:
            created = self._authorize(conn, design_id, key)
            conn.execute(
                designs_table.update()
                .where(designs_table.c.id == design_id)
                .values(**_columns(design), updated=now)
            )
        return DesignRecord(design_id, design, created, now)

    def delete(self, design_id: str, key: str) -> None:
        with self.engine.begin() as conn:
            self._authorize(conn, design_id, key)
            conn.execute(designs_table.delete().where(designs_table.c.id == design_id))

    def _authorize(self, conn: sa.Connection, design_id: str, key: str) -> float:
        t = designs_table
        row = conn.execute(sa.select(t.c.key_hash, t.c.created).where(t.c.id == design_id)).first()
        if row is None:
            raise DesignNotFound(design_id)
        if not hmac.compare_digest(row.key_hash, _hash(key)):
            raise WrongKey(design_id)
        return row.created


def _columns(design: dict[str, Any]) -> dict[str, Any]:
    return {
        "title": design["title"],
        "kind": design["kind"],
        "public": bool(design["public"]),
        "body": json.dumps(design, separators=(",", ":"), allow_nan=False),
    }


def _hash(key: str) -> str:
    return hashlib.sha256(key.encode()).hexdigest()


def _sqlite_engine(url: sa.URL) -> sa.Engine:
    """SQLite in WAL mode with durable commits. The driver's own transaction handling is
    switched off and SQLAlchemy's ``begin`` issues ``BEGIN IMMEDIATE``: a writing transaction
    takes the write lock up front, so two writers wait on each other (``busy_timeout``)
    instead of failing on a read-to-write upgrade; reads (:data:`READ_ONLY`) begin deferred
    and never wait for a writer (WAL)."""
    if url.database and url.database != ":memory:":
        folder = Path(url.database).parent
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ValueError(f"cannot create the data directory {folder}: {exc.strerror}") from None
    engine = sa.create_engine(url, connect_args={"check_same_thread": False})

    @sa.event.listens_for(engine, "connect")
    def _on_connect(dbapi_conn: Any, _record: Any) -> None:
        dbapi_conn.isolation_level = None
        cur = dbapi_conn.cursor()
        try:
            cur.execute("PRAGMA busy_timeout = 10000")
            mode = cur.execute("PRAGMA journal_mode = WAL").fetchone()[0]
            if url.database not in (None, "", ":memory:") and mode.lower() != "wal":
                raise ValueError(f"SQLite refused WAL mode for {url.database} (journal mode {mode})")
            cur.execute("PRAGMA synchronous = FULL")
        finally:
            cur.close()

    @sa.event.listens_for(engine, "begin")
    def _on_begin(conn: sa.Connection) -> None:
        read_only = conn.get_execution_options().get(READ_ONLY, False)
        conn.exec_driver_sql("BEGIN" if read_only else "BEGIN IMMEDIATE")

    return engine
