"""``Annotated`` dependency aliases that routes use and tests override."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, HTTPException, Path

import robots
from robots import Robot


def get_robot(kind: Annotated[str, Path(description="robot kind, e.g. 2rpr-pr")]) -> Robot:
    try:
        return robots.get(kind)
    except KeyError:
        raise HTTPException(
            status_code=404, detail=f"unknown robot {kind!r}; known: {sorted(robots.REGISTRY)}"
        ) from None


RobotDep = Annotated[Robot, Depends(get_robot)]
