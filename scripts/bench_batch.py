#!/usr/bin/env python3
"""Throughput and memory of `warpgraph batch` (figures for docs/performance.md).

    python3 scripts/bench_batch.py [--binary target/release/warpgraph] [--items 100]
                                   [--memory-items 1000] [--memory-scale 0.25]

1. Throughput: ITEMS copies of the bundled 600x400 photograph (with its mask), through one
   `warpgraph batch flow_warp` and through ITEMS separate `warpgraph run flow_warp`
   processes writing the same output; prints both times and the ratio.
2. Memory: a batch of MEMORY_ITEMS images, sampling the process's resident memory
   (VmRSS, from /proc) at every finished item; prints it after the first 10 items and at
   the end, and the largest value.

Needs only Python's standard library and Linux's /proc. Work happens in a temporary
folder, removed at the end.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def rss_mb(pid):
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def copies(folder, source, count):
    os.makedirs(folder)
    for i in range(count):
        shutil.copyfile(source, os.path.join(folder, f"img{i:04d}.png"))


def batch(binary, work, mask, watch_memory=False):
    command = [binary, "batch", "flow_warp", "--input", "image=photos/*.png",
               "--output", "result=out/{stem}.png", "--set", "alpha=-1", "--json", "--force"]
    if mask:
        command += ["--input", "mask=mask.png"]
    started = time.monotonic()
    child = subprocess.Popen(command, cwd=work, stdout=subprocess.PIPE, text=True)
    samples = []
    for line in child.stdout:
        event = json.loads(line)
        if watch_memory and event["event"] == "done":
            samples.append(rss_mb(child.pid))
    if child.wait() != 0:
        sys.exit(f"batch failed: {command}")
    return time.monotonic() - started, samples


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--binary", default=os.path.join(REPO, "target/release/warpgraph"))
    parser.add_argument("--items", type=int, default=100)
    parser.add_argument("--memory-items", type=int, default=1000)
    parser.add_argument("--memory-scale", type=float, default=0.25,
                        help="size of the memory run's images over the photograph's")
    args = parser.parse_args()
    binary = os.path.abspath(args.binary)
    with tempfile.TemporaryDirectory() as work:
        shutil.copyfile(os.path.join(REPO, "samples/coffee_mask.png"), os.path.join(work, "mask.png"))
        copies(os.path.join(work, "photos"), os.path.join(REPO, "samples/coffee.png"), args.items)

        seconds, _ = batch(binary, work, mask=True)
        print(f"batch: {args.items} items in {seconds:.1f} s ({args.items / seconds:.3f} items/s)")

        os.makedirs(os.path.join(work, "single"))
        started = time.monotonic()
        for i in range(args.items):
            subprocess.run(
                [binary, "-q", "run", "flow_warp", "--input", f"image=photos/img{i:04d}.png",
                 "--input", "mask=mask.png", "--set", "alpha=-1",
                 "--output", f"result=single/img{i:04d}.png"],
                cwd=work, check=True, stdout=subprocess.DEVNULL)
        separate = time.monotonic() - started
        print(f"separate runs: {args.items} processes in {separate:.1f} s "
              f"({args.items / separate:.3f} items/s)")
        print(f"batch throughput / separate runs: {separate / seconds:.2f}x")

        if args.memory_items > 0:
            # The photograph resized by warpgraph itself, then copied.
            resized = os.path.join(work, "small.png")
            resize_graph = os.path.join(work, "resize.ron")
            with open(resize_graph, "w") as f:
                f.write(RESIZE_GRAPH.format(scale=args.memory_scale))
            subprocess.run([binary, "-q", "run", resize_graph, "--input", "image=photos/img0000.png",
                            "--output", f"result={resized}"],
                           cwd=work, check=True, stdout=subprocess.DEVNULL)
            shutil.rmtree(os.path.join(work, "photos"))
            shutil.rmtree(os.path.join(work, "out"))
            copies(os.path.join(work, "photos"), resized, args.memory_items)
            seconds, samples = batch(binary, work, mask=False, watch_memory=True)
            samples = [s for s in samples if s is not None]
            print(f"memory: {args.memory_items} items at {args.memory_scale} of 600x400, without "
                  f"the mask, in {seconds:.1f} s ({args.memory_items / seconds:.2f} items/s); "
                  f"resident {samples[min(9, len(samples) - 1)]:.0f} MB after 10 items, "
                  f"{samples[-1]:.0f} MB after the last, at most {max(samples):.0f} MB")


RESIZE_GRAPH = """(
    version: 1,
    nodes: [
        (id: "image", kind: "image_input"),
        (id: "resize", kind: "resize", params: {{"scale": {scale}}}),
    ],
    edges: [(from: "image.image", to: "resize.input")],
    inputs: [(name: "image", node: "image")],
    outputs: [(name: "result", port: "resize.output")],
)
"""

if __name__ == "__main__":
    main()
