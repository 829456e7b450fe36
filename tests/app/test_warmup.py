"""The start-up warm-up of the Stewart FK runs one process at a time (a file lock), so that a
fresh checkout's main process and lab workers do not all compile numba's kernels at once."""

import fcntl
import threading

from app import warmup
from kinematics import stewart


def test_warm_up_waits_while_another_process_holds_the_lock(tmp_path, monkeypatch):
    calls: list[str] = []
    monkeypatch.setattr(stewart, "warm_up", lambda: calls.append("warm") or 1.5)
    path = tmp_path / "warm-up.lock"
    out: list[float] = []
    with open(path, "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)  # "another process" is compiling
        t = threading.Thread(target=lambda: out.append(warmup.warm_up_stewart(str(path))))
        t.start()
        t.join(0.5)
        assert t.is_alive() and calls == []  # waiting for the lock, not warming up
        fcntl.flock(held, fcntl.LOCK_UN)
    t.join(10)
    assert calls == ["warm"] and out == [1.5]


def test_cached_kernels_lists_what_numba_compiled_into_its_cache(tmp_path, monkeypatch):
    """``python -m app.warmup --list`` reads numba's on-disk index: a kernel compiled with
    ``cache=True`` appears with the signature it was compiled for, one entry per signature."""
    import importlib
    import sys

    (tmp_path / "tiny_kernels.py").write_text(
        "from numba import njit\n\n\n@njit(cache=True)\ndef twice(x):\n    return 2 * x\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    mod = importlib.import_module("tiny_kernels")
    try:
        assert mod.twice(2) == 4 and mod.twice(1.5) == 3.0
    finally:
        sys.modules.pop("tiny_kernels", None)
    found = sorted(warmup.cached_kernels([tmp_path]))
    kernel = f"{tmp_path.name}/tiny_kernels.twice"
    assert found == [(kernel, "(float64,)"), (kernel, "(int64,)")], found
