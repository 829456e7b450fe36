"""Server configuration (pydantic-settings; environment variables prefixed ``PAROLAB_``)."""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="PAROLAB_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = 8000
    lab_port: int = 8080
    #: ``NAME=SERIAL_PORT`` entries from ``--hardware`` (issue 7)
    hardware: list[str] = Field(default_factory=list)
    #: bearer token that unlocks hardware control; unset = read-only
    hardware_token: str | None = None
    #: ``tcp://host:port`` of an existing Dask scheduler; None starts a LocalCluster
    dask_scheduler: str | None = None
    #: MJPEG camera URL shown in the real-robot panel
    camera: str | None = None
    #: public URL of the lab shown on the landing page (defaults to host:lab_port)
    lab_url: str | None = None
