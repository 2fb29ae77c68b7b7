"""Runs one experiment and writes every figure its signals support.

    python py/examples/figures.py EXPERIMENT OUTDIR [--quick] [--seed N]

For example ``python py/examples/figures.py ch4-sim1 figs --quick`` writes
``figs/table.png``, ``figs/joints.png``, ``figs/paths_xy.png`` and ``figs/paths_zy.png``
(the thesis' Figure 4.1), plus the run's ``summary.json``, ``table.md`` and log.
``python py/examples/figures.py --list`` lists the experiments. Needs matplotlib: install the
wheel with its ``plot`` extra (``pip install "invdyn-*.whl[plot]"``) or, from a clone,
``pip install "./py[plot]"``.
"""

import argparse
import sys
import time

import invdyn
import invdyn.plot


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("experiment", nargs="?", help="experiment name (see --list)")
    p.add_argument("outdir", nargs="?", help="folder for the figures and the run's outputs")
    p.add_argument("--quick", action="store_true", help="shorten every duration (seconds, not minutes)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random parts")
    p.add_argument("--list", action="store_true", help="list the experiments and exit")
    args = p.parse_args(argv)
    if args.list:
        for name, description in invdyn.experiments().items():
            print(f"{name:22} {description}")
        return 0
    if not args.experiment or not args.outdir:
        p.error("EXPERIMENT and OUTDIR are needed (or --list)")
    start = time.perf_counter()
    try:
        result = invdyn.run(args.experiment, quick=args.quick, seed=args.seed, out=args.outdir)
    except invdyn.InvdynError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(result.table)
    print(f"({time.perf_counter() - start:.1f} s)")
    for name, (png, pdf) in invdyn.plot.all(result, args.outdir).items():
        print(f"{name:16} {png} {pdf}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
