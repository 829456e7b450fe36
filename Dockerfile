# ParoLab: REST API + landing page on 8000, viser lab on 8080.
#   docker build -t parolab . && docker run --rm -p 8000:8000 -p 8080:8080 parolab
FROM python:3.11-slim AS build
WORKDIR /src
RUN python -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH
COPY pyproject.toml constraints.txt README.md ./
COPY app ./app
COPY kinematics ./kinematics
COPY robots ./robots
RUN pip install --no-cache-dir -c constraints.txt .

FROM python:3.11-slim AS run
# libgomp1: numba's OpenMP threading layer (the workspace kernels run on every core).
RUN apt-get update && apt-get install -y --no-install-recommends libgomp1 \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --create-home --uid 10001 parolab
COPY --from=build /opt/venv /opt/venv
WORKDIR /home/parolab/app
COPY --chown=parolab:parolab static ./static
COPY --chown=parolab:parolab app ./app
COPY --chown=parolab:parolab kinematics ./kinematics
COPY --chown=parolab:parolab robots ./robots
ENV PATH=/opt/venv/bin:$PATH PYTHONUNBUFFERED=1
USER parolab
EXPOSE 8000 8080
CMD ["python", "-m", "app", "--host", "0.0.0.0", "--port", "8000", "--lab-port", "8080"]
