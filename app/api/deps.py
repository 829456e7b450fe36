"""``Annotated`` dependency aliases that routes use and tests override."""

from __future__ import annotations

import secrets
from typing import Annotated

from fastapi import Depends, Header, HTTPException, Path, Request

import robots
from app.hardware.driver import HardwareLink
from robots import Robot


async def get_robot(kind: Annotated[str, Path(description="robot kind, e.g. 2rpr-pr")]) -> Robot:
    """The registered robot (``async``: a dict look-up, which FastAPI would otherwise hand to
    its thread pool on every request)."""
    try:
        return robots.get(kind)
    except KeyError:
        raise HTTPException(
            status_code=404, detail=f"unknown robot {kind!r}; known: {sorted(robots.REGISTRY)}"
        ) from None


RobotDep = Annotated[Robot, Depends(get_robot)]


def get_link(
    request: Request, hw_id: Annotated[str, Path(description="hardware id, the NAME of --hardware")]
) -> HardwareLink:
    links = request.app.state.hardware.links
    if hw_id not in links:
        raise HTTPException(404, f"unknown hardware {hw_id!r}; configured: {sorted(links)}")
    return links[hw_id]


def require_control_token(request: Request, authorization: Annotated[str | None, Header()] = None) -> None:
    """401 unless ``Authorization: Bearer <PAROLAB_HARDWARE_TOKEN>``; always 401 when the
    server was started without a token (hardware read-only)."""
    expected = request.app.state.settings.hardware_token
    if expected is None:
        raise HTTPException(
            401, "hardware is read-only: the server was started without PAROLAB_HARDWARE_TOKEN"
        )
    scheme, _, given = (authorization or "").partition(" ")
    if scheme.lower() != "bearer" or not secrets.compare_digest(given.encode(), expected.encode()):
        raise HTTPException(401, "missing or wrong token", headers={"WWW-Authenticate": "Bearer"})


LinkDep = Annotated[HardwareLink, Depends(get_link)]
ControlDep = Annotated[None, Depends(require_control_token)]
