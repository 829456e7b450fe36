# Two commands for a fresh Linux machine with Python 3.11:
#   make run    create .venv, install the pinned dependencies, start the lab
#   make test   same set-up, then run the whole test suite
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python

.PHONY: run test pytest warm bench gallery lint typecheck clean

# Small matrix products run faster single-threaded (and threads oversubscribe 2-core CI).
export OPENBLAS_NUM_THREADS ?= 1
export OMP_NUM_THREADS ?= 1

$(VENV)/.installed: pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -c constraints.txt -e '.[test]'
	touch $@

run: $(VENV)/.installed
	$(PY) -m app $(ARGS)

# The build step of the compiled code: every numba kernel (``cache=True``) compiled once into
# its on-disk cache (the modules' __pycache__) by a tiny run of each computation that uses it,
# so that the test processes, Dask workers and lab children load machine code instead of each
# compiling it in the middle of a test. Remade when a kinematics source changes.
KERNEL_SOURCES := $(shell find kinematics -name '*.py' 2>/dev/null)
$(VENV)/.warm: $(VENV)/.installed $(KERNEL_SOURCES)
	$(PY) -m app.warmup
	touch $@

warm: $(VENV)/.warm

# `make test` is everything CI checks (.ci/run runs just this): mypy once (typecheck), the
# kernels' build step (warm), then pytest in two runs. The tests that do not drive Chromium
# run on TEST_WORKERS pytest-xdist processes, each test file on one of them (a file's module
# fixtures -- a lab server, a Dask cluster, a PostgreSQL cluster -- start once); then the
# browser tests run in one process: Chromium and the lab server under test already fill both
# cores of the CI machine, so two at once made each browser test about 2x slower for no gain.
# TEST_WORKERS=0: the first run in this process too. Both runs always run; the exit status is
# the first failure's. A PYTEST_ARGS selection that leaves one run without tests is fine.
TEST_WORKERS ?= 2

test: typecheck pytest

pytest: $(VENV)/.installed $(VENV)/.warm
	@rc=0; \
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile -m "not browser" $(PYTEST_ARGS) || rc=$$?; \
	[ $$rc -eq 5 ] && [ -n "$(PYTEST_ARGS)" ] && rc=0; \
	rc2=0; $(PY) -m pytest -q -m browser $(PYTEST_ARGS) || rc2=$$?; \
	[ $$rc2 -eq 5 ] && [ -n "$(PYTEST_ARGS)" ] && rc2=0; \
	[ $$rc -ne 0 ] && exit $$rc; exit $$rc2

bench: $(VENV)/.installed
	for f in tests/bench/bench_*.py; do $(PY) $$f || exit 1; done

gallery: $(VENV)/.installed
	$(PY) -m app.lab.gallery --out docs/gallery

lint: $(VENV)/.installed
	$(PY) -m ruff check . && $(PY) -m ruff format --check .

# mypy, configured in pyproject.toml; tests/app is a second run (its helpers import each other
# as top-level modules)
typecheck: $(VENV)/.installed
	$(PY) -m mypy && $(PY) -m mypy tests/app

clean:
	rm -rf $(VENV)
