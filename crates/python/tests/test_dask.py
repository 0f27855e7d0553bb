"""warpgraph.dask on a LocalCluster of two worker processes: the command line's results,
every item exactly once even when a worker dies mid-way."""

import os
import signal
import subprocess
import time

import numpy as np
import pytest

import warpgraph
from conftest import make_image, make_mask, write_png

distributed = pytest.importorskip("distributed")
import warpgraph.dask  # noqa: E402

ITEMS = 24


@pytest.fixture(scope="module")
def collection(tmp_path_factory, cli):
    """24 images, a shared mask, and the command line's results for them."""
    root = tmp_path_factory.mktemp("collection")
    (root / "photos").mkdir()
    for i in range(ITEMS):
        write_png(root / "photos" / f"shot{i}.png", make_image(100 + i))
    write_png(root / "mask.png", make_mask())
    subprocess.run(
        [cli, "batch", "flow_warp", "-q", "--set", "alpha=1",
         "--input", f"image={root / 'photos' / '*.png'}", "--input", f"mask={root / 'mask.png'}",
         "--output", f"result={root / 'cli' / '{stem}.png'}"],
        check=True, capture_output=True,
    )
    return root


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        resources={"GPU": 1},
        dashboard_address=None,
        silence_logs=40,
    )
    with distributed.Client(cluster) as client:
        yield client
    cluster.close()


def same_as_cli(root, folder):
    for i in range(ITEMS):
        mine = warpgraph.read_image(root / folder / f"shot{i}.png")
        theirs = warpgraph.read_image(root / "cli" / f"shot{i}.png")
        assert np.array_equal(mine, theirs), f"shot{i}"


def leftovers(folder):
    return [n for n in os.listdir(folder) if not n.endswith(".png")]


def test_outputs_identical_to_the_cli(collection, client):
    results = warpgraph.dask.process(
        client, "flow_warp", collection / "photos" / "*.png",
        outputs={"result": str(collection / "dask" / "{stem}.png")},
        inputs={"mask": collection / "mask.png"},
        params={"alpha": 1.0},
    )
    assert [r["index"] for r in results] == list(range(ITEMS))
    assert len({r["worker"] for r in results}) == 2, "both workers took items"
    same_as_cli(collection, "dask")
    assert leftovers(collection / "dask") == []


def test_a_worker_killed_mid_way_still_finishes_every_item_once(collection, client):
    pids = client.run(os.getpid)
    killed = []

    out = collection / "killed"

    import threading

    def killer():
        # Wait until some items are written, then kill one worker process outright.
        deadline = time.time() + 120
        while time.time() < deadline:
            if out.exists() and len([n for n in os.listdir(out) if n.endswith(".png")]) >= 4:
                address, pid = next(iter(pids.items()))
                os.kill(pid, signal.SIGKILL)
                killed.append(address)
                return
            time.sleep(0.02)

    thread = threading.Thread(target=killer)
    thread.start()
    results = warpgraph.dask.process(
        client, "flow_warp", collection / "photos" / "*.png",
        outputs={"result": str(out / "{stem}.png")},
        inputs={"mask": collection / "mask.png"},
        params={"alpha": 1.0},
    )
    thread.join()
    assert killed, "a worker was killed while items remained"
    assert sorted(r["index"] for r in results) == list(range(ITEMS))
    assert all("outputs" in r for r in results)
    assert len([n for n in os.listdir(out) if n.endswith(".png")]) == ITEMS
    assert leftovers(out) == [], "no temporary left by the killed worker's write"
    same_as_cli(collection, "killed")


def test_no_worker_with_the_resource_is_refused_not_hung(collection, client):
    with pytest.raises(warpgraph.UsageError, match="offers the resource 'TPU'"):
        warpgraph.dask.process(
            client, "flow_warp", collection / "photos" / "*.png",
            outputs={"result": str(collection / "never" / "{stem}.png")},
            gpu_resource="TPU",
        )


def test_a_job_that_cannot_run_is_refused_before_anything_is_submitted(collection, client):
    with pytest.raises(warpgraph.UsageError, match="`nope` is neither a graph output"):
        warpgraph.dask.process(client, "flow_warp", collection / "photos" / "*.png",
                               outputs={"nope": str(collection / "none" / "{stem}.png")})
    with pytest.raises(warpgraph.UsageError, match="alpha"):
        warpgraph.dask.process(client, "flow_warp", collection / "photos" / "*.png",
                               outputs={"result": str(collection / "none" / "{stem}.png")},
                               params={"alpha": 100.0})


def test_a_bit_depth_that_cannot_be_written_is_refused_on_the_client(collection, client):
    # It failed on every worker, after each item's GPU work.
    with pytest.raises(warpgraph.UsageError, match="bits: 12: expected 8 or 16"):
        warpgraph.dask.process(client, "blur", collection / "photos" / "*.png",
                               outputs={"blurred": str(collection / "none" / "{stem}.png")},
                               bits=12)


def test_outputs_over_inputs_or_each_other_are_refused(collection):
    with pytest.raises(warpgraph.UsageError, match="refusing to overwrite"):
        warpgraph.dask.plan(collection / "photos" / "*.png",
                            {"result": str(collection / "photos" / "{name}")})
    with pytest.raises(warpgraph.UsageError, match="names one file"):
        warpgraph.dask.plan(collection / "photos" / "*.png", {"result": "out/same.png"})
    with pytest.raises(warpgraph.UsageError, match="unknown placeholder"):
        warpgraph.dask.plan(collection / "photos" / "*.png", {"result": "out/{frame}.png"})


def test_inputs_bound_by_an_earlier_call_do_not_carry_over(collection, client):
    items = [collection / "photos" / f"shot{i}.png" for i in range(4)]
    warpgraph.dask.process(client, "flow_warp", items,
                           outputs={"result": str(collection / "masked" / "{stem}.exr")},
                           inputs={"mask": collection / "mask.png"})
    warpgraph.dask.process(client, "flow_warp", items,
                           outputs={"result": str(collection / "bare" / "{stem}.exr")})
    local = warpgraph.Graph.open("flow_warp")
    for item in items:
        expected = local.run(image=item, outputs=["result"])["result"]
        got = warpgraph.read_image(collection / "bare" / f"{item.stem}.exr", "color", "linear")
        assert np.array_equal(got, expected), item.name
