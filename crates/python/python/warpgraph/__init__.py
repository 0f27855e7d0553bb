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

from ._warpgraph import (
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
