"""The suite-wide hook of ``tests/conftest.py``: with ``CI=true`` a skip fails the run."""

import os
import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent

SKIPPING = """
import pytest

def test_absent_tool():
    pytest.skip("tool not installed")

@pytest.mark.skipif(True, reason="never on this machine")
def test_marked():
    pass

def test_runs():
    assert True
"""


def run(tmp_path: Path, ci: str | None) -> subprocess.CompletedProcess:
    (tmp_path / "test_sample.py").write_text(SKIPPING)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTHONPATH"] = str(TESTS)
    if ci is not None:
        env["CI"] = ci
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "conftest", "-p", "no:cacheprovider", "-c", os.devnull]
        + ["--rootdir", str(tmp_path), str(tmp_path / "test_sample.py")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=60,
    )


def test_skips_fail_in_ci(tmp_path):
    p = run(tmp_path, "true")
    assert p.returncode == 1, p.stdout
    assert "1 failed, 1 passed, 1 error" in p.stdout, p.stdout
    assert "skipped in CI (CI=true)" in p.stdout and "tool not installed" in p.stdout


def test_skips_stay_skips_outside_ci(tmp_path):
    p = run(tmp_path, None)
    assert p.returncode == 0, p.stdout
    assert "1 passed, 2 skipped" in p.stdout, p.stdout
