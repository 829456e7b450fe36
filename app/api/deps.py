"""``Annotated`` dependency aliases that routes use and tests override."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Header, HTTPException, Path, Request

import robots
from app.hardware.auth import ReadOnly, Throttled, WrongToken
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
    """401 unless ``Authorization: Bearer <PAROLAB_HARDWARE_TOKEN>`` (always 401 when the
    server was started without a token: hardware read-only); 429 once the client's address
    has sent too many wrong tokens. The check is the lab's too (``HardwareSet.gate``)."""
    scheme, _, given = (authorization or "").partition(" ")
    address = request.client.host if request.client else "unknown"
    try:
        request.app.state.hardware.gate.authorize(given if scheme.lower() == "bearer" else None, address)
    except ReadOnly as exc:
        raise HTTPException(401, str(exc)) from None
    except Throttled as exc:
        raise HTTPException(429, str(exc), headers={"Retry-After": f"{exc.retry_after:.0f}"}) from None
    except WrongToken as exc:
        raise HTTPException(401, str(exc), headers={"WWW-Authenticate": "Bearer"}) from None


LinkDep = Annotated[HardwareLink, Depends(get_link)]
ControlDep = Annotated[None, Depends(require_control_token)]
