"""The package against the command line and against independent computations."""

import ast
import os
import pathlib
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import warpgraph
from conftest import make_image, make_mask, png_size, write_png


def srgb_to_linear(v):
    """The sRGB decoding curve (IEC 61966-2-1), in float64."""
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def test_array_result_equals_the_cli_file_result(tmp_path, cli):
    image, mask = make_image(1), make_mask()
    write_png(tmp_path / "photo.png", image)
    write_png(tmp_path / "mask.png", mask)
    subprocess.run(
        [cli, "run", "flow_warp", "-q", "--set", "alpha=1",
         "--input", f"image={tmp_path / 'photo.png'}", "--input", f"mask={tmp_path / 'mask.png'}",
         "--output", f"result={tmp_path / 'result.exr'}", "--output", f"scale={tmp_path / 'scale.exr'}",
         "--output", f"result={tmp_path / 'result.png'}"],
        check=True, capture_output=True, cwd=tmp_path,
    )
    g = warpgraph.Graph.open("flow_warp")
    g.set(alpha=1)
    out = g.run(image=image, mask=mask, outputs=["result", "scale"])
    assert out["result"].shape == (96, 128, 4) and out["result"].dtype == np.float32
    assert out["scale"].shape == (96, 128)
    cli_result = warpgraph.read_image(tmp_path / "result.exr", "color", "linear")
    cli_scale = warpgraph.read_image(tmp_path / "scale.exr", "scalar")
    assert np.abs(out["result"] - cli_result).max() <= 1e-6
    assert np.abs(out["scale"] - cli_scale).max() <= 1e-5 * np.abs(cli_scale).max()
    # The warp did something: the result is not the input.
    assert np.abs(out["result"][..., :3] - srgb_to_linear(image / 255.0)).max() > 0.05
    # write_image writes what the command line writes.
    warpgraph.write_image(tmp_path / "mine.png", out["result"], type="color")
    mine = warpgraph.read_image(tmp_path / "mine.png")
    theirs = warpgraph.read_image(tmp_path / "result.png")
    assert np.array_equal(mine, theirs)


def test_a_second_run_reruns_only_what_changed(flow_warp):
    g = warpgraph.Graph.open("flow_warp")
    image = make_image(2)
    g.run(image=image, outputs=["result"])
    first = g.report.nodes_run
    assert "analysis" in first and "warp" in first and "compose" in first
    g.run(image=image, outputs=["result"])
    assert g.report.nodes_run == [], "the same array again changes nothing"
    g.set(alpha=1.0)
    g.run(outputs=["result"])
    assert g.report.nodes_run == ["warp", "warp_smoothing", "compose"]
    assert all(n.reason for n in g.report.nodes)
    assert g.report.total_ms > 0
    changed = image.copy()
    changed[0, 0] ^= 1
    g.run(image=changed, outputs=["result"])
    assert g.report.nodes_run == first


@pytest.mark.parametrize("form", ["uint16", "float32-srgb", "float32-linear", "float64-linear"])
def test_every_input_dtype_gives_the_same_result(flow_warp, form):
    image = make_image(3)
    reference = flow_warp.run(image=image, outputs=["result"])["result"]
    if form == "uint16":
        given, encoding = image.astype(np.uint16) * 257, None
    elif form == "float32-srgb":
        given, encoding = (image / 255.0).astype(np.float32), "srgb"
    elif form == "float32-linear":
        # Decoded here, in float64, by the standard's formula: an independent conversion.
        given, encoding = srgb_to_linear(image / 255.0).astype(np.float32), None
    else:
        given, encoding = srgb_to_linear(image / 255.0), "linear"
    result = flow_warp.run(image=given, encoding=encoding, outputs=["result"])["result"]
    assert np.abs(result - reference).max() <= 2e-5


def test_input_arrays_are_converted_as_files_are(flow_warp, tmp_path):
    image = make_image(4)
    write_png(tmp_path / "photo.png", image)
    decoded = ["image.image"]
    from_file = flow_warp.run(image=tmp_path / "photo.png", outputs=decoded)["image.image"]
    from_array = flow_warp.run(image=image, outputs=decoded)["image.image"]
    assert np.array_equal(from_file, from_array)
    rgba = np.dstack([image, np.full(image.shape[:2], 255, np.uint8)])
    grey = image[..., 1]
    assert np.array_equal(flow_warp.run(image=rgba, outputs=decoded)["image.image"], from_array)
    values = flow_warp.run(image=grey, outputs=decoded)["image.image"]
    expected = srgb_to_linear(grey / 255.0)
    assert np.abs(values[..., 0] - expected).max() <= 1e-6
    assert np.abs(values[..., 3] - 1.0).max() == 0.0


def test_errors_are_exceptions_with_the_cli_texts(flow_warp, tmp_path, cli):
    bad = tmp_path / "bad.ron"
    bad.write_text(
        '(version: 1, nodes: [(id: "a", kind: "no_such_kind"), (id: "b", kind: "gaussian_blur")],'
        ' edges: [(from: "a.output", to: "b.nowhere")])'
    )
    with pytest.raises(warpgraph.ValidationError) as caught:
        warpgraph.Graph.open(bad)
    problems = caught.value.problems
    assert len(problems) >= 2
    cli_err = subprocess.run([cli, "validate", str(bad)], capture_output=True, text=True)
    assert cli_err.returncode == 2
    for problem in problems:
        assert problem in cli_err.stderr
    assert str(caught.value).splitlines()[0] in cli_err.stderr

    with pytest.raises(warpgraph.UsageError, match="alpha"):
        flow_warp.set(alpha=100.0)
    with pytest.raises(warpgraph.UsageError, match="neither an exposed parameter"):
        flow_warp.set(nope=1)
    with pytest.raises(warpgraph.UsageError, match="no input `imag`"):
        flow_warp.run(imag=make_image(5))
    with pytest.raises(warpgraph.UsageError, match="H x W"):
        flow_warp.run(image=np.zeros((2, 3, 4, 5), np.uint8))
    with pytest.raises(warpgraph.UsageError, match="int32"):
        flow_warp.run(image=np.zeros((8, 8), np.int32))
    with pytest.raises(warpgraph.UsageError, match="`nope` is neither a graph output"):
        flow_warp.run(image=make_image(5), outputs=["nope"])
    with pytest.raises(warpgraph.UsageError, match="missing.png"):
        flow_warp.run(image=tmp_path / "missing.png")
    unbound = tmp_path / "unbound.ron"
    unbound.write_text(
        '(version: 1, nodes: [(id: "photo", kind: "image_input")],'
        ' inputs: [(name: "image", node: "photo")],'
        ' outputs: [(name: "out", port: "photo.image")])'
    )
    with pytest.raises(warpgraph.UsageError, match="input `image` is not given"):
        warpgraph.Graph.open(unbound).run()
    with pytest.raises(warpgraph.GpuError):
        warpgraph.Graph.open("flow_warp", adapter="no adapter is called this")
    with pytest.raises(warpgraph.UsageError, match="unknown backend"):
        warpgraph.Graph.open("flow_warp", backend="glide")
    # Every error is a warpgraph.Error.
    assert issubclass(warpgraph.ValidationError, warpgraph.Error)
    assert issubclass(warpgraph.GpuError, warpgraph.Error)


def test_two_graphs_in_one_process():
    warp = warpgraph.Graph.open("flow_warp")
    blur = warpgraph.Graph.open("blur")
    rounded = warpgraph.Graph.open("flow_warp")
    rounded.set(alpha=1.0)
    image = make_image(6)
    a1 = warp.run(image=image, outputs=["result"])["result"]
    blurred = blur.run(image=image, outputs=["blurred"])["blurred"]
    b1 = rounded.run(image=image, outputs=["result"])["result"]
    a2 = warp.run(outputs=["result"])["result"]
    assert warp.report.nodes_run == [], "each graph keeps its own cached outputs"
    assert np.array_equal(a1, a2)
    assert np.abs(a1 - b1).max() > 0.01, "the two flow_warp graphs keep their own parameters"
    # A blur of the image: smoother than it, same mean (an independent check of the values).
    linear = srgb_to_linear(image / 255.0)
    assert abs(blurred[..., :3].mean() - linear.mean()) < 0.01
    assert np.abs(np.diff(blurred[..., 1], axis=1)).mean() < np.abs(np.diff(linear[..., 1], axis=1)).mean()
    assert warp.adapter == blur.adapter


def test_parameters_inputs_and_outputs_are_described(flow_warp):
    alpha = flow_warp.parameters["alpha"]
    assert (alpha.type, alpha.min, alpha.max) == ("float", -8.0, 8.0)
    assert list(flow_warp.inputs)[:2] == ["image", "mask"]
    assert flow_warp.inputs["image"].type == "color" and not flow_warp.inputs["image"].optional
    assert flow_warp.inputs["mask"].optional
    assert flow_warp.outputs["flow"].type == "vector"
    assert flow_warp.outputs["tensor"].type == "tensor"
    assert pathlib.Path(flow_warp.examples["image"]).name == "coffee.png"
    g = warpgraph.Graph.open("flow_warp")
    g.set(alpha=0.25)
    assert g.parameters["alpha"].value == 0.25
    kinds = {k.name: k for k in warpgraph.nodes()}
    assert "gaussian_blur" in kinds and kinds["gaussian_blur"].outputs
    adapters = warpgraph.adapters()
    assert sum(a.chosen for a in adapters) == 1


def test_visualisations_and_pictures(flow_warp):
    image = make_image(7)
    out = flow_warp.run(image=image, outputs=["result", "flow", "tensor"], visualize=["flow", "tensor"])
    assert out["flow"].dtype == np.uint8 and out["flow"].shape == (96, 128, 3)
    assert out["tensor"].dtype == np.uint8 and out["result"].dtype == np.float32
    assert len(np.unique(out["flow"].reshape(-1, 3), axis=0)) > 50, "hue varies with direction"
    picture = warpgraph.show(out["result"])
    assert png_size(picture._repr_png_()) == (128, 96)
    assert picture.array.shape == (96, 128, 3)
    big = warpgraph.show(np.zeros((1500, 3000), np.float32), type="mask")
    assert png_size(big._repr_png_()) == (1024, 512)
    with pytest.raises(warpgraph.UsageError, match="not among the outputs"):
        flow_warp.run(outputs=["result"], visualize=["flow"])


def test_the_gil_is_released_during_gpu_work():
    g = warpgraph.Graph.open("flow_warp")
    image = make_image(8, width=256, height=192)
    ticks = 0
    done = threading.Event()

    def work():
        g.run(image=image, outputs=["result"])
        done.set()

    thread = threading.Thread(target=work)
    thread.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    thread.join()
    # Had the run held the GIL, this loop could not have run while it did.
    assert ticks > 20, ticks


def test_read_and_write_images_round_trip(tmp_path):
    values = np.linspace(0, 1, 64 * 32, dtype=np.float32).reshape(32, 64)
    warpgraph.write_image(tmp_path / "mask.png", values, type="mask", bits=16)
    back = warpgraph.read_image(tmp_path / "mask.png", "mask")
    assert np.abs(back - values).max() <= 0.5 / 65535 + 1e-7
    with pytest.raises(warpgraph.UsageError, match="float32"):
        warpgraph.write_image(tmp_path / "x.png", np.zeros((4, 4), np.uint8))
    with pytest.raises(warpgraph.UsageError, match="unsupported file type"):
        warpgraph.write_image(tmp_path / "x.bmp", values)


def test_the_stubs_name_everything_the_module_exports():
    stub = pathlib.Path(warpgraph.__file__).with_name("_warpgraph.pyi")
    tree = ast.parse(stub.read_text())
    names = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    names |= {t.id for n in tree.body if isinstance(n, ast.AnnAssign) for t in [n.target]}
    missing = [n for n in warpgraph.__all__ if n not in names]
    assert missing == []
    graph_stub = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Graph")
    stubbed = {n.name for n in graph_stub.body if isinstance(n, ast.FunctionDef)}
    public = {n for n in dir(warpgraph.Graph) if not n.startswith("_")}
    assert public - stubbed == set()
    assert warpgraph.Graph.run.__doc__ and warpgraph.read_image.__doc__
    assert (pathlib.Path(warpgraph.__file__).parent / "py.typed").exists()


def test_each_pass_is_timed_when_asked():
    g = warpgraph.Graph.open("blur")
    g.run(image=make_image(12), outputs=["blurred"])
    assert not g.time_passes
    assert all(n.passes == [] for n in g.report.nodes)
    g.time_passes = True
    g.set(sigma=2.5)
    g.run(outputs=["blurred"])
    blur = next(n for n in g.report.nodes if n.kind == "gaussian_blur")
    # Its two passes (along x, then y), one dispatch each.
    assert [(p.name, p.dispatches) for p in blur.passes] == [("1:blur", 1), ("2:blur", 1)]
    assert all(p.gpu_ms is None or p.gpu_ms > 0 for p in blur.passes)


def test_a_file_changed_on_disk_is_read_again(tmp_path):
    g = warpgraph.Graph.open("blur")
    path = tmp_path / "photo.png"
    write_png(path, make_image(9))
    first = g.run(image=path, outputs=["blurred"])["blurred"]
    g.run(image=path, outputs=["blurred"])
    assert g.report.nodes_run == []
    write_png(path, make_image(10))
    os.utime(path, (time.time() + 5, time.time() + 5))
    second = g.run(image=path, outputs=["blurred"])["blurred"]
    assert "blur" in g.report.nodes_run
    fresh = warpgraph.Graph.open("blur").run(image=path, outputs=["blurred"])["blurred"]
    assert np.array_equal(second, fresh) and not np.array_equal(first, second)


def test_none_unbinds_an_optional_input_and_a_port_may_be_asked_for_twice():
    image, mask = make_image(11), make_mask()
    g = warpgraph.Graph.open("flow_warp")
    masked = g.run(image=image, mask=mask, outputs=["result"])["result"]
    unmasked = g.run(mask=None, outputs=["result", "compose.output"])
    reference = warpgraph.Graph.open("flow_warp").run(image=image, outputs=["result"])["result"]
    assert np.array_equal(unmasked["result"], reference)
    assert np.array_equal(unmasked["compose.output"], reference)
    assert not np.array_equal(masked, reference)
    with pytest.raises(warpgraph.UsageError, match="no input `imag`"):
        g.run(image=image, encoding={"imag": "linear"})


def test_a_job_is_checked_without_a_gpu_and_nonfinite_values_follow_the_policy():
    assert warpgraph.check("flow_warp", outputs=["result", "flow", "compose.output"]) == [
        ("result", "color"), ("flow", "vector"), ("compose.output", "color")]
    with pytest.raises(warpgraph.UsageError, match="`nope` is neither a graph output"):
        warpgraph.check("flow_warp", outputs=["nope"])
    with pytest.raises(warpgraph.UsageError, match="alpha"):
        warpgraph.check("flow_warp", params={"alpha": 100.0})
    with pytest.raises(warpgraph.ValidationError):
        warpgraph.check("no_such_graph")
    image = (make_image(12) / 255.0).astype(np.float32)
    image[3, 4, 1] = np.nan
    with pytest.raises(warpgraph.UsageError, match="1 NaN"):
        warpgraph.Graph.open("blur").run(image=image)
    zeroed = warpgraph.Graph.open("blur", nonfinite="zero")
    decoded = zeroed.run(image=image, outputs=["photo.image"])["photo.image"]
    assert decoded[3, 4, 1] == 0.0 and np.isfinite(decoded).all()
    with pytest.raises(warpgraph.UsageError, match="nonfinite"):
        warpgraph.Graph.open("blur", nonfinite="sometimes")


def test_a_call_that_fails_binds_nothing(tmp_path):
    g = warpgraph.Graph.open("flow_warp")
    first, second = make_image(13), make_image(14)
    before = g.run(image=first, outputs=["result"])["result"]
    with pytest.raises(warpgraph.UsageError, match="missing.png"):
        g.run(image=second, mask=tmp_path / "missing.png", outputs=["result"])
    after = g.run(outputs=["result"])["result"]
    assert g.report.nodes_run == [] and np.array_equal(before, after)


def test_a_first_open_on_a_headless_machine_prints_nothing():
    # Mesa printed "XDG_RUNTIME_DIR is invalid or not set" twice on every first open.
    env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
    code = "import warpgraph; warpgraph.adapters(); print('ran')"
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ran"
    assert "XDG_RUNTIME_DIR" not in done.stderr, done.stderr
