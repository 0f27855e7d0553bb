"""warpgraph: GPU node graphs for image processing, on NumPy arrays.

Open a graph, set its parameters, run it on arrays or files::

    import warpgraph
    g = warpgraph.Graph.open("flow_warp")        # a standard graph, or a .ron file
    g.parameters                                  # names, types, ranges, defaults
    g.set(alpha=-1.0)                             # sharpen
    out = g.run(image=photo, mask=mask)           # dict of float32 arrays
    g.set(alpha=1.0)                              # round
    out = g.run()                                 # only what alpha affects runs again
    g.report                                      # which nodes ran, and how long it took
    warpgraph.show(out["result"])                 # displayed inline in a notebook

The engine stays alive inside the ``Graph``: its nodes' outputs stay on the GPU between
runs. ``warpgraph.dask`` maps a collection of files over a Dask cluster.
"""

import os as _os
import tempfile as _tempfile

# Mesa's Vulkan drivers look for a Wayland display when they start and print an "error:"
# line (twice: once per instance) when XDG_RUNTIME_DIR is unset, as on headless servers and
# in CI. As the command line does, a private folder stands in, set before the native module
# can create a device; a value the user set is kept.
if "XDG_RUNTIME_DIR" not in _os.environ and _os.name == "posix":
    _runtime_dir = _os.path.join(_tempfile.gettempdir(), f"warpgraph-runtime-dir-{_os.getuid()}")
    try:
        _os.makedirs(_runtime_dir, mode=0o700, exist_ok=True)
        _os.chmod(_runtime_dir, 0o700)
        _os.environ["XDG_RUNTIME_DIR"] = _runtime_dir
    except OSError:
        pass

from ._warpgraph import (  # noqa: E402
    Adapter,
    Error,
    GpuError,
    Graph,
    NodeKindInfo,
    NodeRun,
    Parameter,
    PassRun,
    Picture,
    Port,
    Report,
    UsageError,
    ValidationError,
    __version__,
    adapters,
    check,
    graphs,
    nodes,
    port_types,
    read_image,
    show,
    write_image,
)

__all__ = [
    "Adapter",
    "Error",
    "GpuError",
    "Graph",
    "NodeKindInfo",
    "NodeRun",
    "Parameter",
    "PassRun",
    "Picture",
    "Port",
    "Report",
    "UsageError",
    "ValidationError",
    "__version__",
    "adapters",
    "check",
    "graphs",
    "nodes",
    "port_types",
    "read_image",
    "show",
    "write_image",
]
