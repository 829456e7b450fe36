"""Who may control the hardware: the token check shared by the REST API and the lab.

The server's ``PAROLAB_HARDWARE_TOKEN`` must be at least :data:`MIN_TOKEN_CHARS` characters
(an empty or short one is refused at start by :func:`check_server_token`; unset means
read-only). :class:`ControlGate` compares a presented token in constant time, logs every
failure with the client's address (never the token) and throttles an address after
:data:`MAX_FAILURES` failures within :data:`WINDOW_S` seconds: further attempts from it are
refused without being compared until the window has passed.
"""

from __future__ import annotations

import logging
import secrets
import threading
import time
from collections import deque
from collections.abc import Callable

MIN_TOKEN_CHARS = 16
MAX_FAILURES = 10
WINDOW_S = 60.0
MAX_TRACKED_ADDRESSES = 10_000  #: bound on the failure table (oldest addresses dropped)

log = logging.getLogger("parolab.hardware.auth")


def check_server_token(
    token: str | None, name: str = "PAROLAB_HARDWARE_TOKEN", unset: str = "read-only hardware"
) -> str | None:
    """The configured token, unchanged; ValueError if it is set but empty or short (``name``
    is the setting named in the message, ``unset`` what leaving it unset gives)."""
    if token is None:
        return None
    if len(token.strip()) < MIN_TOKEN_CHARS:
        raise ValueError(
            f"{name} is {len(token)} characters; it must have at least "
            f"{MIN_TOKEN_CHARS} (not counting surrounding spaces). Unset it for {unset}, "
            "or generate one: python -c 'import secrets; print(secrets.token_urlsafe(24))'"
        )
    return token


class ReadOnly(Exception):
    """The server has no token: nobody may control the hardware."""


class WrongToken(Exception):
    """The presented token is missing or wrong."""


class Throttled(Exception):
    """Too many wrong tokens from this address; ``retry_after`` seconds until it may retry."""

    def __init__(self, retry_after: float) -> None:
        super().__init__(f"too many wrong tokens; retry in {retry_after:.0f} s")
        self.retry_after = retry_after


class ControlGate:
    """The one token check; thread-safe (the REST threadpool and lab callbacks share it)."""

    def __init__(
        self,
        token: str | None,
        *,
        max_failures: int = MAX_FAILURES,
        window_s: float = WINDOW_S,
        clock: Callable[[], float] = time.monotonic,
        what: str = "hardware",
        setting: str = "PAROLAB_HARDWARE_TOKEN",
    ) -> None:
        self._token = check_server_token(token, setting, f"no {what} access")
        self.what = what
        self.max_failures = max_failures
        self.window_s = window_s
        self._clock = clock
        self._mu = threading.Lock()
        self._failures: dict[str, deque[float]] = {}
        self._throttle_logged: dict[str, float] = {}

    @property
    def read_only(self) -> bool:
        return self._token is None

    def authorize(self, given: str | None, address: str) -> None:
        """Return if ``given`` is the server's token; else raise ReadOnly, Throttled or
        WrongToken (a wrong token is counted against ``address``)."""
        if self._token is None:
            raise ReadOnly("hardware is read-only: the server was started without PAROLAB_HARDWARE_TOKEN")
        now = self._clock()
        with self._mu:
            recent = self._recent_locked(address, now)
            if len(recent) >= self.max_failures:
                retry = recent[0] + self.window_s - now
                if self._throttle_logged.get(address, -1e18) < now - self.window_s:
                    self._throttle_logged[address] = now
                    log.warning(
                        "%s token: %s throttled after %d failures in %.0f s",
                        self.what,
                        address,
                        len(recent),
                        self.window_s,
                    )
                raise Throttled(max(retry, 1.0))
        ok = given is not None and secrets.compare_digest(given.encode(), self._token.encode())
        with self._mu:
            if ok:
                self._failures.pop(address, None)
                return
            recent = self._recent_locked(address, now)
            recent.append(now)
            self._failures[address] = recent
            while len(self._failures) > MAX_TRACKED_ADDRESSES:
                del self._failures[next(iter(self._failures))]
            count = len(recent)
        log.warning(
            "%s token: wrong or missing token from %s (%d of %d allowed in %.0f s)",
            self.what,
            address,
            count,
            self.max_failures,
            self.window_s,
        )
        raise WrongToken("missing or wrong token")

    def failures(self, address: str) -> int:
        """Wrong tokens from ``address`` within the window."""
        with self._mu:
            return len(self._recent_locked(address, self._clock()))

    def _recent_locked(self, address: str, now: float) -> deque[float]:
        recent = self._failures.get(address, deque())
        while recent and recent[0] <= now - self.window_s:
            recent.popleft()
        if not recent:
            self._failures.pop(address, None)
        return recent
