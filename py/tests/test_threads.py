"""Batch loops run without the GIL, and models can be shared between threads."""

import threading
import time

import numpy as np

import invdyn


def runs_without_gil(call, min_seconds=0.15):
    """True if another Python thread runs while `call()` is busy in Rust."""
    start = time.perf_counter()
    call()
    duration = time.perf_counter() - start
    assert duration >= min_seconds, f"batch too short to judge ({duration:.3f} s)"
    entered = threading.Event()

    def work():
        entered.set()
        call()

    t = threading.Thread(target=work)
    t0 = time.perf_counter()
    t.start()
    entered.wait()
    time.sleep(0.02)  # gives the worker the GIL; returning needs it back
    woke = time.perf_counter() - t0
    t.join()
    return woke < duration / 2


def sized(make, target=0.6):
    """A call on a batch whose rows take about `target` seconds (measured on 2000 rows)."""
    probe = 2000
    start = time.perf_counter()
    make(probe)()
    per_row = max(time.perf_counter() - start, 1e-6) / probe
    return make(int(probe + target / per_row))


def test_robot_batches_release_the_gil(puma):
    def make(n):
        q = np.random.default_rng(0).uniform(-1, 1, (n, 6))
        return lambda: puma.mass_matrix(q)

    assert runs_without_gil(sized(make))


def test_learner_batches_release_the_gil():
    def make(n):
        x = np.random.default_rng(1).uniform(-1, 1, (n, 2))
        y = np.sin(x[:, :1])
        m = invdyn.Lwpr(2, 1)
        return lambda: m.update(x, y)

    assert runs_without_gil(sized(make))


def test_models_shared_between_threads(puma):
    m = invdyn.Lwpr(1, 1, init_D=50)
    x = np.linspace(-1, 1, 2000)[:, None]
    errors = []

    def worker(k):
        try:
            for _ in range(5):
                m.update(x[k::4], np.sin(x[k::4]))
                m.predict(x[::10])
                puma.rne(x[:50].repeat(6, axis=1), np.zeros((50, 6)), np.zeros((50, 6)))
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    assert m.n_data == 5 * 2000
