"""CI type-checks the tree with mypy (configured in pyproject.toml) once, through ``make test``,
and the robot contract is one mypy enforces: a robot that declares a board's Protocol with the
wrong signature fails."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _mypy(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mypy", *args], cwd=ROOT, capture_output=True, text=True)


def test_ci_runs_mypy_once_through_make_test() -> None:
    """The tree's mypy run is ``make typecheck``, a prerequisite of ``make test`` (what
    ``.ci/run`` runs, and what a developer runs), not a test: inside the suite it was a
    60-120 s test and CI ran it a second time. ``make -n`` lists the commands without
    running them: both mypy runs and numba's kernel build step, before pytest; pytest runs
    twice, every non-browser test on the xdist workers, then every browser test."""
    r = subprocess.run(["make", "-n", "-B", "test"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    mypy = [i for i, line in enumerate(lines) if "-m mypy" in line]
    pytest_ = [i for i, line in enumerate(lines) if "-m pytest" in line]
    assert len(pytest_) == 2 and len(mypy) == 1, lines
    first, second = (lines[i] for i in pytest_)
    assert '-m "not browser"' in first and "-n 2" in first, first  # xdist only without Chromium
    assert "-m browser" in second and " -n " not in second, second
    assert lines[mypy[0]].count("-m mypy") == 2 and "-m mypy tests/app" in lines[mypy[0]], lines
    warm = [i for i, line in enumerate(lines) if "-m app.warmup" in line]
    assert mypy[0] < pytest_[0] and warm and warm[0] < pytest_[0], lines  # kernels built first
    ci = (ROOT / ".ci" / "run").read_text()
    commands = [line.strip() for line in ci.splitlines() if line.strip().startswith("make ")]
    assert commands == ["make test"], commands


@pytest.mark.timeout(900)
def test_mypy_refuses_a_robot_that_breaks_the_contract(tmp_path: Path) -> None:
    bad = tmp_path / "bad_robot.py"
    bad.write_text(
        textwrap.dedent(
            """
            import numpy as np

            from robots import CuspFinder, ThreeRPR, ThreeRPRGeometry


            class BadRPR(ThreeRPR, CuspFinder[ThreeRPRGeometry]):
                def cusps(self, g: ThreeRPRGeometry, fixed: str) -> np.ndarray:  # wrong signature
                    return np.zeros((0, 3))


            def geometry_of(robot: ThreeRPR) -> ThreeRPRGeometry:
                return robot.presets["thesis-3.4.2"]  # fine: presets hold the robot's geometry


            def wrong_geometry(robot: ThreeRPR) -> int:
                return robot.default_geometry  # the geometry is not an int
            """
        )
    )
    r = _mypy(str(bad))
    out = r.stdout
    assert r.returncode == 1, out
    assert 'Signature of "cusps" incompatible with supertype' in out, out
    assert 'Incompatible return value type (got "ThreeRPRGeometry", expected "int")' in out, out
    fine = 1 + bad.read_text().splitlines().index(
        '    return robot.presets["thesis-3.4.2"]  # fine: presets hold the robot\'s geometry'
    )
    assert f"bad_robot.py:{fine}:" not in out, out
