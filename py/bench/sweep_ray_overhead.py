#!/usr/bin/env python3
"""The Ray backend's overhead against the local pool: the same sweep (default: 16 quick
samples of Simulation III with PD and CT) run by `invdyn.sweep(backend="local",
workers=N)` and by `invdyn.sweep(backend="ray")` on a local Ray of N CPUs. `ray.init`
is timed apart (it is paid once per session); each backend runs `--repeats` times after
one warm-up run (which also starts Ray's worker processes), and the best and median wall
times are compared. Not a test: the numbers depend on the machine.

    python py/bench/sweep_ray_overhead.py [--samples 16] [--cpus 2] [--repeats 3] [--chunk-size K]

Needs `pip install 'invdyn[ray]'`. Checks that both backends give the same rows.
"""

import argparse
import statistics
import time

import pandas as pd

import invdyn


def spec(samples: int) -> dict:
    return {
        "kind": "sweep",
        "name": "ray-overhead",
        "description": "the Ray backend's overhead",
        "base": "ch4-sim3",
        "controllers": ["PD", "CT"],
        "sampler": "latin-hypercube",
        "samples": samples,
        "quick_samples": samples,
        "seed": 1,
        "axis": [
            {"name": "error_set", "target": "plant.error_scale", "grid": [0.05, 0.2]},
            {"name": "mass", "target": "plant.masses", "uniform": [-1.0, 1.0]},
            {"name": "inertia", "target": "plant.inertias", "uniform": [-1.0, 1.0]},
        ],
    }


def timed(f):
    t = time.perf_counter()
    out = f()
    return time.perf_counter() - t, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--cpus", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--chunk-size", type=int, default=None, help="samples per Ray task (default: 2 chunks per CPU)")
    args = ap.parse_args()
    import ray

    s = spec(args.samples)
    local = lambda: invdyn.sweep(s, quick=True, workers=args.cpus)  # noqa: E731
    remote = lambda: invdyn.sweep(s, backend="ray", quick=True, chunk_size=args.chunk_size)  # noqa: E731

    t_init, _ = timed(lambda: ray.init(num_cpus=args.cpus, include_dashboard=False, log_to_driver=False))
    try:
        t_warm_ray, first = timed(remote)
        t_warm_local, want = timed(local)
        pd.testing.assert_frame_equal(first, want)
        times = {"local": [], "ray": []}
        for _ in range(args.repeats):
            # interleaved, so that a slow phase of the machine hits both alike
            t, df = timed(local)
            times["local"].append(t)
            t, got = timed(remote)
            times["ray"].append(t)
            pd.testing.assert_frame_equal(got, df)
    finally:
        ray.shutdown()

    rows = len(want)
    print(f"sweep: {args.samples} quick samples x 2 controllers = {rows} rows; {args.cpus} CPUs; "
          f"ray {ray.__version__}; chunk size {args.chunk_size or 'default'}")
    print(f"ray.init (local Ray, {args.cpus} CPUs): {t_init:.2f} s (once per session; not counted below)")
    print(f"warm-up: local {t_warm_local:.2f} s, ray {t_warm_ray:.2f} s (first tasks start the workers)")
    for k, v in times.items():
        print(f"{k:>5}: " + ", ".join(f"{x:.2f}" for x in v) + f" s (best {min(v):.2f}, median {statistics.median(v):.2f})")
    best = 100.0 * (min(times["ray"]) / min(times["local"]) - 1.0)
    med = 100.0 * (statistics.median(times["ray"]) / statistics.median(times["local"]) - 1.0)
    print(f"Ray overhead over the local pool: {best:+.1f} % (best), {med:+.1f} % (median); goal < 10 %")
    print("rows identical on both backends: yes")


if __name__ == "__main__":
    main()
