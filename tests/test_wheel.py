"""Smoke test of the built wheel, standing in for the Docker build (same steps as the Dockerfile).

The wheel is built offline (``--no-build-isolation`` with the pinned setuptools of this venv)
from a copy of the sources, installed with ``--no-deps`` into a fresh venv, and the server is
started from that venv outside the source tree. The dependencies are this venv's: a ``.pth``
file appends its site-packages to the fresh venv's path *after* the wheel (a path listed in a
``.pth`` does not run that directory's own ``.pth`` files, so the editable install's finder
stays off and ``app`` can only come from the wheel).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import sysconfig
import time
import urllib.request
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "setup.py", "README.md", "app", "kinematics", "robots", "static")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(url: str) -> tuple[int, str]:
    with urllib.request.urlopen(url, timeout=5) as r:
        return r.status, r.read().decode()


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The python of a fresh venv holding only the wheel (dependencies borrowed via .pth)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "*.nbi", "*.nbc")
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=ignore)
        else:
            shutil.copy2(path, src / name)
    dist = tmp / "dist"
    build = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q"]
    r = subprocess.run([*build, "-w", str(dist), str(src)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = dist.glob("parolab-*.whl")

    env_dir = tmp / "venv"
    venv.create(env_dir, with_pip=False)
    py = env_dir / "bin" / "python"
    install = [sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(wheel)]
    r = subprocess.run(install, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    purelib = subprocess.check_output(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]
    )
    ours = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (Path(purelib.decode().strip()) / "zz_parolab_deps.pth").write_text("\n".join(sorted(ours)) + "\n")
    return py


def _outside_env(home: Path) -> dict[str, str]:
    """The environment of a process run from the fresh venv: no ``PYTHONPATH`` (a checkout on
    it, as the helpers' ``PYTHONPATH=$PWD`` runs have, would shadow the wheel's ``app``) and no
    ``PAROLAB_`` settings of the test run."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PAROLAB_") and k != "PYTHONPATH"}
    return env | {"HOME": str(home), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def test_the_wheel_holds_the_code_and_the_landing_page(installed: Path, tmp_path: Path) -> None:
    code = (
        "import app, kinematics, robots, importlib.resources as r, app.api as a;"
        "print(app.__file__); print(kinematics.__file__); print(a.STATIC_DIR);"
        "print((r.files('app.static') / 'index.html').is_file())"
    )
    out = subprocess.check_output(
        [str(installed), "-c", code], cwd=tmp_path, env=_outside_env(tmp_path), text=True
    ).split("\n")
    venv_dir = str(installed.parents[1])
    assert out[0].startswith(venv_dir) and out[1].startswith(venv_dir), out
    assert out[2].startswith(venv_dir) and out[2].endswith("app/static"), out
    assert out[3] == "True"


def test_the_installed_server_serves_the_landing_page_and_the_api(installed: Path, tmp_path: Path) -> None:
    port, lab_port = _free_port(), _free_port()
    env = _outside_env(tmp_path)
    cmd = [str(installed), "-m", "app", "--port", str(port), "--lab-port", str(lab_port)]
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        deadline = time.monotonic() + 60
        while True:
            assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
            try:
                status, html = _get(f"http://127.0.0.1:{port}/")
                break
            except OSError:
                assert time.monotonic() < deadline, "the installed server did not answer in 60 s"
                time.sleep(0.2)
        assert status == 200
        assert "<title>ParoLab" in html and "{{ROBOTS}}" not in html
        assert "<code>5r</code>" in html and "<code>stewart</code>" in html
        assert f"http://127.0.0.1:{lab_port}" in html
        status, css = _get(f"http://127.0.0.1:{port}/static/style.css")
        assert status == 200 and css == (ROOT / "static" / "style.css").read_text()
        status, robots = _get(f"http://127.0.0.1:{port}/api/v1/robots")
        assert status == 200 and '"kind":"5r"' in robots.replace(" ", "")
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            out, _ = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
    assert proc.returncode == 0, out
    assert "ParoLab stopped." in out


def test_the_dockerfile_builds_the_wheel_from_the_same_sources() -> None:
    """The image's build stage copies exactly the sources this test builds the wheel from,
    and .dockerignore lets all of them (and nothing else) into the build context."""
    dockerfile = (ROOT / "Dockerfile").read_text()
    build = dockerfile.split("AS build", 1)[1].split("\nFROM ", 1)[0]
    copied = {w for line in build.splitlines() if line.startswith("COPY ") for w in line.split()[1:-1]}
    assert copied | {"pyproject.toml", "constraints.txt"} == set(SOURCES) | {"constraints.txt"}
    assert "pip wheel --no-deps --no-build-isolation" in build
    allowed = {
        line[1:].rstrip("/")
        for line in (ROOT / ".dockerignore").read_text().splitlines()
        if line.startswith("!")
    }
    assert allowed == set(SOURCES) | {"constraints.txt"}
