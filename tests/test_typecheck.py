"""The tree passes mypy (configured in pyproject.toml), and the robot contract is one mypy
enforces: a robot that declares a board's Protocol with the wrong signature fails."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _mypy(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mypy", *args], cwd=ROOT, capture_output=True, text=True)


@pytest.mark.timeout(900)
def test_mypy_passes() -> None:
    r = _mypy()
    assert r.returncode == 0, r.stdout + r.stderr
    r = _mypy("tests/app")
    assert r.returncode == 0, r.stdout + r.stderr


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
