"""The Stewart FK's compiled path tracker releases the GIL (``nogil=True``): while a batch of
paths is tracked in one thread, another thread of the process keeps running Python. In the
lab, the background complete FK of a Stewart tab then leaves the other tabs' threads free."""

import threading
import time

import numpy as np

from kinematics import _homotopy_kernels as HK
from kinematics import stewart as K

#: leg-length vectors solved in one call: 40 paths each, one kernel call of a few hundred ms
BATCH = 8


def test_python_runs_in_another_thread_while_the_path_tracker_runs(monkeypatch):
    """Kernel spans (start, end) are recorded around every ``track_paths`` call; the main
    thread stamps the clock in a Python loop meanwhile. Holding the GIL, the kernel would let
    no stamp fall in the middle half of its longest span (only around its entry and exit,
    within a switch interval); released, the loop keeps stamping through it."""
    real = HK.track_paths
    spans: list[tuple[float, float]] = []

    def timed(*args):
        t0 = time.perf_counter()
        out = real(*args)
        spans.append((t0, time.perf_counter()))
        return out

    monkeypatch.setattr(HK, "track_paths", timed)
    rng = np.random.default_rng(0)
    a = rng.uniform(-1, 1, (6, 3))
    b = rng.uniform(-1, 1, (6, 3))
    K.forward(a, b, K.inverse(a, b, np.array([0.1, -0.1, 1.5, 0.2, -0.1, 0.3])))  # compiled
    spans.clear()
    x = np.array([0.1, -0.1, 1.5, 0.2, -0.1, 0.3]) + rng.uniform(-0.05, 0.05, (BATCH, 6))
    rho = K.inverse(a, b, x)
    done = threading.Event()
    errors: list[BaseException] = []

    def solve() -> None:
        try:
            K.forward(a, b, rho)
        except BaseException as exc:  # shown below, not lost in the thread
            errors.append(exc)
        finally:
            done.set()

    stamps: list[float] = []
    worker = threading.Thread(target=solve)
    worker.start()
    while not done.is_set():
        stamps.append(time.perf_counter())
        sum(range(100))  # Python work between the stamps
    worker.join()
    assert not errors, errors
    assert spans, "the FK did not call the path tracker"
    t0, t1 = max(spans, key=lambda s: s[1] - s[0])
    # the span is many switch intervals long, so "the middle half" is far from entry and exit
    assert t1 - t0 > 10 * 0.005, (t1 - t0, len(spans))
    lo, hi = t0 + 0.25 * (t1 - t0), t1 - 0.25 * (t1 - t0)
    middle = [t for t in stamps if lo < t < hi]
    assert len(middle) > 0, f"no Python ran during the {1e3 * (t1 - t0):.0f} ms kernel call"
