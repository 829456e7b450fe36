"""Test-wide settings: Starlette's TestClient reaches the app as ``Host: testserver``, a name
the trusted-hosts check refuses unless it is configured (as an operator would configure a
lab's host name)."""

from __future__ import annotations

import os

os.environ.setdefault("PAROLAB_TRUSTED_HOSTS", '["testserver"]')
