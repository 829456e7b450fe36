# syntax=docker/dockerfile:1.7
# ParoLab: REST API + landing page on 8000, viser lab on 8080.
#   docker build -t parolab . && docker run --rm -p 8000:8000 -p 8080:8080 parolab
# Extra arguments go to `python -m app` (e.g. --hardware, see README "Docker").
# The install steps are those of tests/test_wheel.py: a wheel built with --no-build-isolation
# by the pinned setuptools, installed with --no-deps over the pinned dependencies.

FROM python:3.11-slim AS base
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PYTHONUNBUFFERED=1 \
    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1
RUN python -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH
WORKDIR /src
COPY pyproject.toml constraints.txt ./

FROM base AS build
# the wheel only: this stage's copy of the sources never reaches the image
RUN pip install -c constraints.txt setuptools
COPY setup.py README.md ./
COPY static ./static
COPY app ./app
COPY kinematics ./kinematics
COPY robots ./robots
RUN pip wheel --no-deps --no-build-isolation -w /dist .

FROM base AS run
# libgomp1: numba's OpenMP threading layer (the workspace kernels run on every core).
RUN apt-get update && apt-get install -y --no-install-recommends libgomp1 \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --create-home --uid 10001 parolab
# 1. the dependencies, from pyproject.toml and the pins alone: this layer is rebuilt only
#    when those two files change, not on every code change
RUN python -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))" \
        > /tmp/requirements.txt \
    && pip install -c constraints.txt -r /tmp/requirements.txt && rm /tmp/requirements.txt
# 2. the code, once: the wheel from the build stage (bind-mounted, so not kept in a layer)
RUN --mount=type=bind,from=build,source=/dist,target=/dist pip install --no-deps /dist/*.whl
# 3. numba's on-disk cache, compiled now instead of at every container start (~19 s cold,
#    ~1 s cached, measured on the dev machine). The cache lives outside site-packages so the
#    non-root user can read it (numba ignores a cache directory it cannot write to). It is
#    compiled for the build machine's CPU; a container on another CPU model compiles once
#    more into the same cache. (NUMBA_CPU_NAME=generic would make it portable, but the
#    HyReCRo kernel then ran 1.6-4x slower: 39-75 ms instead of 19-24 ms per 2e5 samples.)
ENV NUMBA_CACHE_DIR=/opt/numba-cache
RUN python - <<'PY' && chown -R parolab:parolab /opt/numba-cache
import numpy as np

from kinematics.hyrecro import workspace as H
from kinematics.workspace import warm_up

print(f"numba: workspace engine kernels {warm_up():.1f} s", flush=True)
q = np.tile([20.0, 0.0, 20.0, 0.0, 20.0, 0.0, 20.0, 0.0, 0.1, 0.2], (8, 1))
H.actuated_map((4.0, 4.0, 19.0, 6.0, 15.6, 16.0), q)  # HyReCRo of thesis 6.5.1
print("numba: HyReCRo actuated kernel compiled", flush=True)
from robots.stewart import Stewart

stewart = Stewart()
stewart.fk(stewart.default_geometry, stewart.home(stewart.default_geometry))  # FK path tracker
print("numba: Stewart FK tracker compiled", flush=True)
from kinematics.dynamics.threerrr import warm_up as warm_up_3rrr

print(f"numba: 3RRR dynamics kernels {warm_up_3rrr():.1f} s", flush=True)
PY
USER parolab
WORKDIR /home/parolab
EXPOSE 8000 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD ["python", "-c", "import urllib.request as u; u.urlopen('http://127.0.0.1:8000/api/v1/robots', timeout=4)"]
ENTRYPOINT ["python", "-m", "app", "--host", "0.0.0.0", "--port", "8000", "--lab-port", "8080"]
