#!/usr/bin/env python3
"""Throughput of `warpgraph.dask` (figures for docs/performance.md).

    python scripts/bench_dask.py [--items 100] [--workers 2]

ITEMS copies of the bundled 600x400 photograph (shifted by a pixel each, so that no two
items are the same image), with its mask, through flow_warp (alpha = -1):

1. one process: one `warpgraph.Graph` running the items one after the other, each read
   from its file and its result written as the Dask task writes it;
2. `warpgraph.dask.process` on a LocalCluster of WORKERS worker processes (one thread and
   one GPU resource unit each).

Prints both times (the cluster's start-up not counted, each worker's first item, which
builds its pipelines, counted), the throughputs and the ratio. Needs the package with its
`dask` extra installed in the running Python. Work happens in a temporary folder, removed
at the end.
"""

import argparse
import os
import shutil
import tempfile
import time

import numpy as np

import warpgraph


def make_items(folder, count):
    photo = warpgraph.read_image("builtin:samples/coffee.png")
    mask = warpgraph.read_image("builtin:samples/coffee_mask.png", "mask")
    os.makedirs(os.path.join(folder, "photos"))
    for i in range(count):
        warpgraph.write_image(
            os.path.join(folder, "photos", f"item{i:04d}.png"), np.roll(photo, i, axis=1)
        )
    warpgraph.write_image(os.path.join(folder, "mask.png"), mask, type="mask")


def one_process(folder, files):
    out = os.path.join(folder, "single")
    os.makedirs(out)
    g = warpgraph.Graph.open("flow_warp")
    g.set(alpha=-1.0)
    result_type = g.outputs["result"].type
    started = time.perf_counter()
    for path in files:
        arrays = g.run(image=path, mask=os.path.join(folder, "mask.png"), outputs=["result"])
        stem = os.path.splitext(os.path.basename(path))[0]
        warpgraph.write_image(os.path.join(out, f"{stem}.png"), arrays["result"], type=result_type)
    return time.perf_counter() - started


def on_dask(folder, workers):
    import distributed

    import warpgraph.dask

    cluster = distributed.LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        resources={"GPU": 1},
        dashboard_address=None,
        silence_logs=40,
    )
    try:
        with distributed.Client(cluster) as client:
            started = time.perf_counter()
            results = warpgraph.dask.process(
                client,
                "flow_warp",
                os.path.join(folder, "photos", "*.png"),
                outputs={"result": os.path.join(folder, "dask", "{stem}.png")},
                inputs={"mask": os.path.join(folder, "mask.png")},
                params={"alpha": -1.0},
            )
            elapsed = time.perf_counter() - started
    finally:
        cluster.close()
    per_worker = {}
    for r in results:
        per_worker[r["worker"]] = per_worker.get(r["worker"], 0) + 1
    return elapsed, sorted(per_worker.values())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--items", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    folder = tempfile.mkdtemp(prefix="warpgraph-bench-dask-")
    try:
        make_items(folder, args.items)
        files = sorted(
            os.path.join(folder, "photos", n) for n in os.listdir(os.path.join(folder, "photos"))
        )
        print(f"adapter: {warpgraph.Graph.open('flow_warp').adapter}")
        single = one_process(folder, files)
        print(f"one process: {args.items} items in {single:.1f} s "
              f"({args.items / single:.2f} items/s)")
        elapsed, split = on_dask(folder, args.workers)
        print(f"dask, {args.workers} workers: {args.items} items in {elapsed:.1f} s "
              f"({args.items / elapsed:.2f} items/s; items per worker {split})")
        print(f"ratio: {single / elapsed:.2f}x the one process's throughput")
        for i in (0, len(files) // 2, len(files) - 1):
            stem = os.path.splitext(os.path.basename(files[i]))[0]
            a = warpgraph.read_image(os.path.join(folder, "single", f"{stem}.png"))
            b = warpgraph.read_image(os.path.join(folder, "dask", f"{stem}.png"))
            assert np.array_equal(a, b), f"{stem}: the two runs differ"
        print("the two runs wrote the same results (items checked: first, middle, last)")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
