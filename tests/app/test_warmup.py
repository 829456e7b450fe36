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
