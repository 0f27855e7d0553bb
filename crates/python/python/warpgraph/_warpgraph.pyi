"""Type stubs of the compiled module, warpgraph._warpgraph (re-exported by warpgraph)."""

import os
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, "os.PathLike[str]"]
ImageArray = npt.NDArray[Union[np.uint8, np.uint16, np.float32, np.float64]]
ParamValue = Union[float, int, bool, str, tuple[float, ...]]

class Error(Exception):
    """Base class of every error warpgraph raises."""

class ValidationError(Error):
    """The graph cannot be used; every problem found is in `problems`."""

    problems: list[str]

class UsageError(Error):
    """What the caller gave is at fault: an unknown input, output or parameter, a value
    out of range, an array that does not fit its port, a file that cannot be read."""

class GpuError(Error):
    """No adapter can run the graph, the device was lost, or the GPU failed or timed out."""

class Port:
    """An input or output of a graph or of a node kind."""

    name: str
    type: str
    """`color`, `scalar`, `vector`, `tensor`, `warp` or `mask`."""
    description: str
    optional: bool

class Parameter:
    """A parameter of a graph (exposed) or of a node kind."""

    name: str
    type: str
    """`float`, `int`, `bool`, `enum`, `vec2`, `vec4`, `colour` or `path`."""
    description: str
    default: ParamValue
    value: ParamValue
    min: Optional[float]
    max: Optional[float]
    choices: Optional[list[str]]

class NodeKindInfo:
    """A node kind of the library."""

    name: str
    category: str
    description: str
    inputs: list[Port]
    outputs: list[Port]
    parameters: list[Parameter]
    origin: str

class Adapter:
    """A GPU adapter found on this machine."""

    name: str
    backend: str
    device_type: str
    driver: str
    unusable: Optional[str]
    chosen: bool

class PassRun:
    """One pass of a node's manifest, as it ran."""

    name: str
    dispatches: int
    gpu_ms: Optional[float]

class NodeRun:
    """A node that ran in an evaluation, and why."""

    id: str
    kind: str
    reason: str
    dispatches: int
    gpu_ms: Optional[float]
    passes: list[PassRun]

class Report:
    """What an evaluation did."""

    nodes_run: list[str]
    nodes: list[NodeRun]
    gpu_ms: Optional[float]
    total_ms: float

class Picture:
    """An image to look at; Jupyter displays it inline."""

    @property
    def array(self) -> npt.NDArray[np.uint8]:
        """H x W x 3 sRGB bytes, full size."""
    @property
    def size(self) -> tuple[int, int]:
        """Width and height in pixels."""
    def _repr_png_(self) -> bytes:
        """PNG of the picture, its longest side at most 1024 pixels."""

class Graph:
    """A graph bound to a GPU device; its nodes' outputs stay on the GPU between runs."""

    @staticmethod
    def open(
        graph: PathLike,
        *,
        nodes: Sequence[PathLike] = ...,
        backend: Optional[str] = None,
        adapter: Optional[str] = None,
        nonfinite: str = "error",
        accept_truncated: bool = False,
    ) -> "Graph":
        """Opens a standard graph by name (`"flow_warp"`) or a graph file. Raises
        ValidationError (with every problem) or GpuError. `nonfinite` ("error", "zero",
        "clamp") and `accept_truncated` are the command line's `--nonfinite` and
        `--accept-truncated`."""
    @property
    def path(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def adapter(self) -> str:
        """The adapter the graph runs on, and its backend."""
    @property
    def inputs(self) -> dict[str, Port]: ...
    @property
    def examples(self) -> dict[str, "os.PathLike[str]"]:
        """Each input's example file; `g.run(**g.examples)` runs on them."""
    @property
    def outputs(self) -> dict[str, Port]: ...
    @property
    def parameters(self) -> dict[str, Parameter]: ...
    @property
    def time_passes(self) -> bool:
        """Whether runs time each pass of a node on its own (`NodeRun.passes`)."""
    @time_passes.setter
    def time_passes(self, on: bool) -> None: ...
    @property
    def report(self) -> Optional[Report]:
        """What the last run did."""
    def set(self, **params: Any) -> None:
        """Sets parameters by exposed name or as `node.param`; all are checked first."""
    def run(
        self,
        *,
        outputs: Optional[Sequence[str]] = None,
        encoding: Union[None, str, Mapping[str, str]] = None,
        visualize: Union[None, bool, str, Sequence[str]] = None,
        **inputs: Union[ImageArray, PathLike, None],
    ) -> dict[str, npt.NDArray[Any]]:
        """Evaluates the graph: float32 arrays of the outputs' values (uint8 pictures for
        those in `visualize`). Inputs are arrays, file paths, or None (unbound); only what
        changed runs."""

def read_image(
    path: PathLike, type: str = "color", encoding: Optional[str] = None
) -> npt.NDArray[np.float32]:
    """Reads an image file as a port of `type` would: linear float32 values."""

def write_image(
    path: PathLike,
    array: npt.NDArray[np.floating[Any]],
    type: Optional[str] = None,
    encoding: str = "srgb",
    bits: int = 8,
) -> None:
    """Writes port values to an image file atomically, as the command line writes outputs."""

def show(array: npt.NDArray[np.floating[Any]], type: Optional[str] = None) -> Picture:
    """A picture of port values, for a notebook."""

def nodes(nodes: Sequence[PathLike] = ...) -> list[NodeKindInfo]:
    """The node kinds of the library, sorted by name."""

def adapters(*, backend: Optional[str] = None, adapter: Optional[str] = None) -> list[Adapter]:
    """The GPU adapters found, best first, and which one graphs run on."""

def check(
    graph: PathLike,
    *,
    outputs: Optional[Sequence[str]] = None,
    params: Optional[Mapping[str, Any]] = None,
    nodes: Sequence[PathLike] = ...,
) -> list[tuple[str, str]]:
    """Checks a job without a GPU: the graph is valid, the parameters accepted, the outputs
    exist. Returns (output, port type) pairs."""

def graphs() -> list[tuple[str, str]]:
    """The standard graphs: (name, description), the names `Graph.open` takes."""

def port_types() -> list[str]:
    """The port types' names."""

def _remove_orphaned_temporaries(folders: Sequence[PathLike]) -> int:
    """Removes the temporaries of atomic writes left in `folders` by ended processes of
    this host (used by `warpgraph.dask`)."""
