"""Scale-out on Dask: the items of a collection mapped over a cluster.

Each worker keeps one warm engine per graph (a worker plugin), so the device, the shader
pipelines and every input shared by all items are set up once per worker, not per item.
Tasks ask for one unit of a GPU resource, so that a worker started with
``--resources GPU=1`` runs one item at a time on its GPU. Outputs are written atomically
(a temporary beside the target, renamed when whole): a task that Dask retries, or runs
again after its worker was lost, rewrites the same files with the same content and leaves
nothing half-written.

    from dask.distributed import Client
    import warpgraph.dask

    client = Client("scheduler:8786")
    results = warpgraph.dask.process(
        client, "flow_warp", "photos/*.jpg",
        outputs={"result": "out/{stem}_sharp.png"},
        params={"alpha": -1.0},
    )

Progress shows on Dask's dashboard (task prefix ``warpgraph``) and, with
``show_progress=True``, through ``distributed.progress``.
"""

from __future__ import annotations

import glob as _glob
import os
import re
import string
import time
import uuid
from collections import OrderedDict
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence, Union

import warpgraph

try:
    from distributed import WorkerPlugin, get_worker, progress
except ImportError as e:  # pragma: no cover - depends on what is installed
    raise ImportError(
        "warpgraph.dask needs Dask's distributed scheduler: pip install 'warpgraph[dask]'"
    ) from e

__all__ = ["WarpgraphPlugin", "PLUGIN_NAME", "process", "plan"]

#: The name the worker plugin is registered under.
PLUGIN_NAME = "warpgraph"

#: The placeholders a template may use, as ``warpgraph batch`` names them.
PLACEHOLDERS = ("stem", "name", "ext", "parent", "index")

PathLike = Union[str, "os.PathLike[str]"]

#: The image files items are taken from in a folder, and outputs may be written as.
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".exr")


class WarpgraphPlugin(WorkerPlugin):
    """A Dask worker plugin holding one open ``warpgraph.Graph`` per graph and settings,
    reused by every task the worker runs. At most ``max_graphs`` stay open (the least
    recently used is closed first), so a worker serving many different graphs stays
    bounded in GPU memory."""

    name = PLUGIN_NAME

    def __init__(self, max_graphs: int = 4):
        self.max_graphs = max_graphs
        self.graphs: "OrderedDict[tuple, warpgraph.Graph]" = OrderedDict()
        self.worker = None

    def setup(self, worker):
        self.worker = worker

    def teardown(self, worker):
        self.graphs.clear()

    def graph(self, spec: Mapping[str, Any]) -> "warpgraph.Graph":
        """The open graph for ``spec`` (graph, parameters, node folders, adapter choice)."""
        key = (
            spec["graph"],
            repr(sorted(spec["params"].items())),
            tuple(spec["nodes"]),
            spec["backend"],
            spec["adapter"],
        )
        graph = self.graphs.get(key)
        if graph is None:
            graph = warpgraph.Graph.open(
                spec["graph"],
                nodes=spec["nodes"],
                backend=spec["backend"],
                adapter=spec["adapter"],
            )
            if spec["params"]:
                graph.set(**spec["params"])
            self.graphs[key] = graph
            while len(self.graphs) > self.max_graphs:
                self.graphs.popitem(last=False)
        self.graphs.move_to_end(key)
        return graph


def _fill(template: str, item: Path, index: int) -> str:
    """A template filled for one item: ``{stem}``, ``{name}``, ``{ext}``, ``{parent}``
    (the item's folder's name), ``{index}`` (its place in the collection, from 0)."""
    ext = item.suffix[1:] if item.suffix else ""
    return template.format(
        stem=item.stem, name=item.name, ext=ext, parent=item.parent.name, index=index
    )


def _check_template(template: str, what: str) -> bool:
    """Whether ``template`` has placeholders; refuses unknown ones."""
    fields = [f for _, f, _, _ in string.Formatter().parse(template) if f is not None]
    unknown = [f for f in fields if f.split(":")[0].split("!")[0] not in PLACEHOLDERS]
    if unknown:
        raise warpgraph.UsageError(
            f"{what}: unknown placeholder {{{unknown[0]}}} in {template!r} "
            f"(the placeholders are {', '.join('{' + p + '}' for p in PLACEHOLDERS)})"
        )
    return bool(fields)


def _natural_key(path: str):
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path)]


def _collect(files: Union[PathLike, Iterable[PathLike]]) -> list[Path]:
    """The items: a glob pattern, a folder (its image files), or a list of paths."""
    if isinstance(files, (str, os.PathLike)):
        text = os.fspath(files)
        if os.path.isfile(text):
            found = [text]
        elif os.path.isdir(text):
            found = [
                os.path.join(text, n)
                for n in os.listdir(text)
                if n.lower().endswith(IMAGE_EXTENSIONS)
            ]
        else:
            found = _glob.glob(text)
        if not found:
            raise warpgraph.UsageError(f"{text}: no files match")
        return [Path(p).absolute() for p in sorted(found, key=_natural_key)]
    return [Path(os.fspath(p)).absolute() for p in files]


def plan(
    files: Union[PathLike, Iterable[PathLike]],
    outputs: Mapping[str, str],
    inputs: Optional[Mapping[str, PathLike]] = None,
    input: Optional[str] = None,
) -> list[dict]:
    """The work of each item, checked before anything runs: its input files and the files
    it writes. Refuses an output that would overwrite an input (of any item) or that two
    items would both write, an output file type that cannot be written, templates with
    unknown placeholders, and ``inputs`` binding ``input`` (the items' input) too."""
    items = _collect(files)
    if not outputs:
        raise warpgraph.UsageError("outputs: name at least one output to write")
    inputs = dict(inputs or {})
    if input is not None and input in inputs:
        raise warpgraph.UsageError(
            f"input `{input}` takes the items; it cannot also be bound in inputs="
        )
    per_item = {n: _check_template(os.fspath(t), f"input `{n}`") for n, t in inputs.items()}
    for name, template in outputs.items():
        if not _check_template(template, f"output `{name}`") and len(items) > 1:
            raise warpgraph.UsageError(
                f"output `{name}`: {template!r} names one file for {len(items)} items; "
                "use a placeholder such as {stem}"
            )
    work = []
    for index, item in enumerate(items):
        bound = {
            name: str(Path(_fill(os.fspath(t), item, index) if per_item[name] else t).absolute())
            for name, t in inputs.items()
        }
        written = {
            name: str(Path(_fill(template, item, index)).absolute())
            for name, template in outputs.items()
        }
        work.append({"index": index, "item": str(item), "inputs": bound, "outputs": written})
    for w in work:
        for name, path in w["outputs"].items():
            if os.path.splitext(path)[1].lower() not in IMAGE_EXTENSIONS:
                raise warpgraph.UsageError(
                    f"output `{name}`: {path}: unsupported file type "
                    "(use .png, .jpg, .tif or .exr)"
                )
    read = {os.path.realpath(w["item"]) for w in work}
    read |= {os.path.realpath(p) for w in work for p in w["inputs"].values()}
    writers: dict[str, str] = {}
    for w in work:
        for name, path in w["outputs"].items():
            real = os.path.realpath(path)
            if real in read:
                raise warpgraph.UsageError(
                    f"output `{name}` of {w['item']}: {path} is an input of this run; "
                    "refusing to overwrite it"
                )
            if real in writers:
                raise warpgraph.UsageError(
                    f"output `{name}`: {path} would be written by {writers[real]} and by "
                    f"{w['item']}; add a placeholder ({{parent}}, {{index}}) to tell them apart"
                )
            writers[real] = w["item"]
    return work


def _run_item(work: dict, spec: dict) -> dict:
    """One item on the worker that runs it: the worker's warm graph, outputs written
    atomically. A fault of the item (an unreadable file) is returned, not raised, so that
    Dask does not retry what cannot succeed; a fault of the GPU is raised, so that Dask
    retries it (on another worker if this one is lost)."""
    worker = get_worker()
    plugin = worker.plugins.get(PLUGIN_NAME)
    if plugin is None:  # a worker that joined before the plugin was registered
        plugin = WarpgraphPlugin()
        worker.plugins[PLUGIN_NAME] = plugin
    started = time.perf_counter()
    result = {"index": work["index"], "item": work["item"], "worker": worker.address}
    try:
        graph = plugin.graph(spec)
        input_name = spec["input"] or _first_input(graph)
        # Every input is bound afresh: what an earlier call bound on this warm graph must
        # not carry over (an input not given is unbound).
        bound = {name: None for name in graph.inputs if name != input_name}
        bound.update(work["inputs"])
        bound[input_name] = work["item"]
        arrays = graph.run(outputs=list(work["outputs"]), **bound)
        types = graph.outputs
        for name, path in work["outputs"].items():
            port_type = types[name].type if name in types else None
            warpgraph.write_image(path, arrays[name], type=port_type, bits=spec["bits"])
    except warpgraph.GpuError:
        raise  # the device's fault: Dask retries it, on another worker if need be
    except warpgraph.Error as e:
        result.update(error=str(e), seconds=time.perf_counter() - started)
        return result
    report = graph.report
    result.update(
        outputs=work["outputs"],
        seconds=time.perf_counter() - started,
        nodes_run=len(report.nodes_run) if report else 0,
        gpu_ms=report.gpu_ms if report else None,
    )
    return result


def _remove_orphaned_temporaries(folders: list[str]) -> int:
    """Removes from `folders` the temporaries of atomic writes left by processes of this
    host that have ended; returns how many."""
    return warpgraph._warpgraph._remove_orphaned_temporaries(folders)


def _first_input(graph: "warpgraph.Graph") -> str:
    required = [name for name, port in graph.inputs.items() if not port.optional]
    if not required:
        raise warpgraph.UsageError(
            f"graph {graph.name}: it has no required input for the items; pass input=..."
        )
    return required[0]


def _plugin_registered(dask_scheduler=None) -> bool:
    return PLUGIN_NAME in dask_scheduler.worker_plugins


def _workers_with(client, resource: str) -> tuple[int, int]:
    """How many workers the cluster has, and how many offer ``resource``."""

    def resources(dask_scheduler=None):
        return [dict(ws.resources) for ws in dask_scheduler.workers.values()]

    found = client.run_on_scheduler(resources)
    return len(found), sum(1 for r in found if r.get(resource, 0) >= 1)


def process(
    client,
    graph: PathLike,
    files: Union[PathLike, Iterable[PathLike]],
    outputs: Mapping[str, str],
    *,
    input: Optional[str] = None,
    inputs: Optional[Mapping[str, PathLike]] = None,
    params: Optional[Mapping[str, Any]] = None,
    nodes: Sequence[PathLike] = (),
    backend: Optional[str] = None,
    adapter: Optional[str] = None,
    bits: int = 8,
    gpu_resource: Optional[str] = "GPU",
    retries: int = 2,
    show_progress: bool = False,
    errors: str = "raise",
) -> list[dict]:
    """Runs ``graph`` on every file of ``files`` over the Dask cluster of ``client``.

    ``files`` is a glob pattern, a folder or a list of paths (run in natural order). Each
    binds the graph input ``input`` (default: the graph's first required input).
    ``outputs`` maps graph outputs (or ``node.port``) to templates of the files to write:
    ``{stem}``, ``{name}``, ``{ext}``, ``{parent}``, ``{index}``. ``inputs`` binds the other
    inputs, to one file for all items or to a template. ``params`` sets parameters as
    ``Graph.set`` does. Paths are resolved here, on the client: the workers must see the
    same file system (a shared one on a cluster).

    Each task asks for one unit of ``gpu_resource`` (start workers with
    ``--resources GPU=1``; ``None`` asks for nothing). A task whose worker is lost is
    rescheduled by Dask; one that raises is retried ``retries`` times. An item that fails
    for a reason of its own (an unreadable file) is not retried.

    Returns one dict per item, in the order of ``files``: ``index``, ``item``, ``worker``,
    ``seconds``, and ``outputs`` (the files written) or ``error``. With ``errors="raise"``
    (the default), a ``warpgraph.Error`` listing the failed items is raised once every item
    has finished; with ``errors="return"`` they are only in the results.
    """
    if errors not in ("raise", "return"):
        raise warpgraph.UsageError(f"errors: {errors!r}: expected 'raise' or 'return'")
    # Checked here, as write_image would on each worker after the item's GPU work.
    if bits not in (8, 16):
        raise warpgraph.UsageError(f"bits: {bits!r}: expected 8 or 16")
    work = plan(files, outputs, inputs, input)
    # The graph, its parameters and its outputs checked here, once, without a GPU: a job
    # that cannot run fails before anything is submitted, not once per item.
    warpgraph.check(graph, outputs=list(outputs), params=dict(params or {}), nodes=list(nodes))
    folders = sorted({os.path.dirname(p) for w in work for p in w["outputs"].values()})
    for folder in folders:
        os.makedirs(folder, exist_ok=True)
    graph_arg = os.fspath(graph)
    if os.path.exists(graph_arg):
        graph_arg = str(Path(graph_arg).absolute())
    spec = {
        "graph": graph_arg,
        "params": dict(params or {}),
        "nodes": [str(Path(os.fspath(n)).absolute()) for n in nodes],
        "backend": backend,
        "adapter": adapter,
        "input": input,
        "bits": bits,
    }
    resources = None
    if gpu_resource:
        workers, with_gpu = _workers_with(client, gpu_resource)
        if workers and not with_gpu:
            raise warpgraph.UsageError(
                f"none of the cluster's {workers} workers offers the resource "
                f"{gpu_resource!r}, so no task would ever start: start them with "
                f"`--resources {gpu_resource}=1` (LocalCluster(resources={{'{gpu_resource}': 1}})), "
                "or pass gpu_resource=None"
            )
        resources = {gpu_resource: 1}
    # Registered once: registering again would replace the plugin on every worker and
    # close the graphs it keeps warm.
    if not client.run_on_scheduler(_plugin_registered):
        client.register_plugin(WarpgraphPlugin(), name=PLUGIN_NAME)
    run_id = uuid.uuid4().hex[:8]
    futures = client.map(
        _run_item,
        work,
        spec=spec,
        key=[f"warpgraph-{run_id}-{w['index']}" for w in work],
        resources=resources,
        retries=retries,
        pure=False,
    )
    if show_progress:
        progress(futures)
    results = client.gather(futures)
    # A worker killed outright (SIGKILL, a lost machine) cannot remove the temporary of the
    # write it was in; its item ran again elsewhere. Each host's workers, and the client,
    # remove the temporaries their host's ended processes left in the output folders.
    client.run(_remove_orphaned_temporaries, folders)
    _remove_orphaned_temporaries(folders)
    failed = [r for r in results if "error" in r]
    if failed and errors == "raise":
        lines = "\n".join(f"  {r['item']}: {r['error']}" for r in failed)
        raise warpgraph.Error(f"{len(failed)} of {len(results)} items failed:\n{lines}")
    return results
