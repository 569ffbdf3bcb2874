"""A study in process and on a LocalCluster of two worker processes: times and their ratio.

Prints the in-process time of a study (``--cases`` cases x ``--orbits`` orbits, a Monte
Carlo over the release and the air; numba's threads on every core), the same study on a
``LocalCluster`` with two worker processes of one thread each (the cluster's start-up not
counted), their ratio, the per-task overhead (the cluster's time beyond the in-process one,
per task and worker), and a projection to 10 and 100 workers that assumes the work divides
evenly, the per-task overhead stays, and the scheduler keeps up (one scheduler hands out a
few thousand tasks per second). Both runs give the same bits (checked here).

Run: .venv/bin/python bench/study.py [--cases 100000] [--orbits 200]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numba  # noqa: E402

import tethermodel as tm  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=100_000)
    ap.add_argument("--orbits", type=int, default=200)
    a = ap.parse_args()
    grid = {"sample": range(a.cases)}
    tm.study({"sample": range(4)}, 2)  # compile (or load) the kernels
    t = time.perf_counter()  # in process: numba's threads on every core
    local = tm.study(grid, a.orbits)
    t_local = time.perf_counter() - t
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.run(lambda: tm.study({"sample": range(4)}, 2))  # warm the workers
        tasks = []
        t = time.perf_counter()
        remote = tm.study(grid, a.orbits, client=client,
                          progress=lambda done, n: tasks.append(n))
        t_cluster = time.perf_counter() - t
    n_tasks = tasks[-1]
    assert remote.identical(local), "the cluster study differs from the in-process one"
    cores = numba.config.NUMBA_NUM_THREADS
    overhead = (t_cluster - t_local) * 2 / n_tasks  # per task, beyond the in-process work
    print(f"{a.cases} cases x {a.orbits} orbits, {n_tasks} tasks")
    print(f"in process ({cores} cores): {t_local:.1f} s; LocalCluster (2 workers of 1 thread): "
          f"{t_cluster:.1f} s; ratio {t_cluster / t_local:.2f}")
    print(f"per-task overhead: {overhead * 1e3:.0f} ms")
    work = t_local * cores  # core-seconds
    for w in (10, 100):
        print(f"projected on {w} workers: {work / w + max(overhead, 0) * n_tasks / w:.1f} s "
              f"(core-seconds / {w} + overhead x tasks / {w})")


if __name__ == "__main__":
    main()
