"""Fixtures of the package's tests: the command-line binary to compare with, and small
test images written by an encoder of the tests' own (not warpgraph's)."""

import os
import pathlib
import struct
import zlib

import numpy as np
import pytest

import warpgraph

REPO = pathlib.Path(__file__).resolve().parents[3]


def write_png(path, pixels):
    """An 8-bit PNG of `pixels` (H x W grey, or H x W x 3 RGB, uint8), no filtering."""
    pixels = np.ascontiguousarray(pixels, dtype=np.uint8)
    height, width = pixels.shape[:2]
    colour = 2 if pixels.ndim == 3 else 0
    rows = pixels.reshape(height, -1)
    raw = b"".join(b"\x00" + row.tobytes() for row in rows)

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", width, height, 8, colour, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw))
    pathlib.Path(path).write_bytes(png + chunk(b"IEND", b""))


def png_size(data):
    """Width and height from a PNG's IHDR chunk."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def make_image(seed, width=128, height=96):
    """A smooth RGB image with shading-like gradients (uint8), different per seed."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width].astype(np.float64)
    cx, cy = rng.uniform(0.3, 0.7) * width, rng.uniform(0.3, 0.7) * height
    r = np.hypot(x - cx, y - cy) / max(width, height)
    shade = 0.5 + 0.5 * np.cos(6.0 * r + rng.uniform(0, 3)) * np.exp(-2.0 * r)
    stripes = 0.15 * np.sin((x * rng.uniform(0.1, 0.3)) + (y * rng.uniform(0.05, 0.2)))
    tint = rng.uniform(0.6, 1.0, size=3)
    rgb = np.clip((shade + stripes)[..., None] * tint, 0, 1)
    return np.round(rgb * 255).astype(np.uint8)


def make_mask(width=128, height=96):
    """A disc (uint8 grey)."""
    y, x = np.mgrid[0:height, 0:width]
    inside = np.hypot(x - width / 2, y - height / 2) < 0.4 * min(width, height)
    return np.where(inside, 255, 0).astype(np.uint8)


@pytest.fixture(scope="session")
def cli():
    """The `warpgraph` binary: $WARPGRAPH_CLI, or the checkout's debug or release build."""
    candidates = [os.environ.get("WARPGRAPH_CLI")] if os.environ.get("WARPGRAPH_CLI") else [
        REPO / "target" / "debug" / "warpgraph",
        REPO / "target" / "release" / "warpgraph",
    ]
    for candidate in candidates:
        if candidate and os.access(candidate, os.X_OK):
            return str(candidate)
    pytest.fail(
        "no warpgraph binary to compare with: build it (cargo build --bin warpgraph) or set "
        "WARPGRAPH_CLI"
    )


@pytest.fixture(scope="session")
def flow_warp():
    """One flow_warp graph for the tests that only read from it."""
    return warpgraph.Graph.open("flow_warp")
