"""Server configuration (pydantic-settings; environment variables prefixed ``PAROLAB_``)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from app.hardware.auth import check_server_token

#: the lab scene's lighting choices (see ``Settings.lab_lighting``, app/lab/lighting.py)
LabLighting = Literal["environment", "lights"]

#: lab worker processes allowed at most
MAX_LAB_WORKERS = 64


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="PAROLAB_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = 8000
    lab_port: int = 8080
    #: lab worker processes behind the lab port; None = one per core (1 with ``hardware``)
    lab_workers: int | None = None
    #: ``NAME=SERIAL_PORT`` entries from ``--hardware``
    hardware: list[str] = Field(default_factory=list)
    #: bearer token that unlocks hardware control; unset = read-only; set = at least 16 characters
    hardware_token: str | None = None
    #: bearer token of the teacher's view (``/teacher``); unset = no teacher view; set = at
    #: least 16 characters
    teacher_token: str | None = None
    #: ``tcp://host:port`` or ``tls://host:port`` of an existing Dask scheduler; None starts
    #: a LocalCluster
    dask_scheduler: str | None = None
    #: directory holding ``ca.pem``, ``client.pem`` and ``client-key.pem`` for a ``tls://``
    #: scheduler (see README, "Workspace jobs")
    dask_tls: str | None = None
    #: MJPEG camera URL shown in the real-robot panel
    camera: str | None = None
    #: public URL of the lab shown on the landing page (defaults to host:lab_port)
    lab_url: str | None = None
    #: request bodies over this many bytes get a 413
    max_body_bytes: int = 32 * 1024 * 1024
    #: queued or running workspace jobs allowed per client address (one full design sweep),
    #: and in total (429 beyond)
    max_jobs_per_client: int = 64
    max_jobs_total: int = 128
    #: bytes of finished workspace results kept in memory; older ones spill to ``data_dir``
    results_memory_bytes: int = 512 * 1024 * 1024
    #: where saved designs (``designs.sqlite3``) and spilled workspace results (npz) go;
    #: None = designs in the per-user data directory, results in a temporary directory
    data_dir: str | None = None
    #: SQLAlchemy URL of the design database (``postgresql://user@host/db`` for a department
    #: server); None = SQLite in ``data_dir``
    database_url: str | None = None
    #: saved designs kept at most (a save beyond gets a 507)
    max_designs: int = 100_000
    #: host names (besides localhost and IP addresses) that browsers may reach the server by;
    #: a request with any other ``Host`` is refused (DNS rebinding), and the lab's websocket
    #: refuses an ``Origin`` that is not the page's own trusted host
    trusted_hosts: list[str] = Field(default_factory=list)
    #: the lab scene's lighting: ``environment`` = viser's image-based lighting (its built-in
    #: city HDRI); ``lights`` = a hemisphere light instead, for browsers that render WebGL in
    #: software (no GPU: thin clients, virtual machines, headless CI), where the HDRI's decode
    #: and prefilter cost each page ~10 s of CPU (see app/lab/lighting.py)
    lab_lighting: LabLighting = "environment"

    @field_validator("hardware_token")
    @classmethod
    def _token_long_enough(cls, token: str | None) -> str | None:
        return check_server_token(token)

    @field_validator("lab_workers")
    @classmethod
    def _workers_in_range(cls, n: int | None) -> int | None:
        if n is not None and not 1 <= n <= MAX_LAB_WORKERS:
            raise ValueError(f"PAROLAB_LAB_WORKERS (--lab-workers) must be between 1 and {MAX_LAB_WORKERS}")
        return n

    @field_validator("teacher_token")
    @classmethod
    def _teacher_token_long_enough(cls, token: str | None) -> str | None:
        return check_server_token(token, "PAROLAB_TEACHER_TOKEN (--teacher-token)", "no teacher view")
