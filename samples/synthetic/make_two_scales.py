#!/usr/bin/env python3
"""Writes two_scales.png, an object with two superimposed scales for multi-scale warping
(graphs/flow_warp_multiscale.ron): a large Gaussian bump (sigma 34 px) carrying a grid of
small ones (sigma 2.5 px, 24 px apart), as a grey level in linear light,

    0.15 + 0.55 G(x, y; 128, 96, 34) + sum over the grid of 0.12 G(x, y; cx, cy, 2.5),

stored sRGB-encoded in 16 bits so that an image input's default decoding gives these
values back. tests/multiscale_warping.rs builds the same image in closed form and checks
this file against it. Standard library only:
    python3 samples/synthetic/make_two_scales.py
"""

import math
import struct
import zlib
from pathlib import Path

WIDTH, HEIGHT = 256, 192
BIG = (128.0, 96.0, 34.0, 0.55)
SMALL_SIGMA, SMALL_HEIGHT = 2.5, 0.12
SMALL_CENTRES = [(cx, cy) for cy in range(24, HEIGHT - 16, 24) for cx in range(24, WIDTH - 16, 24)]


def gaussian(x, y, cx, cy, sigma):
    return math.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * sigma * sigma))


def value(x, y):
    v = 0.15 + BIG[3] * gaussian(x, y, BIG[0], BIG[1], BIG[2])
    for cx, cy in SMALL_CENTRES:
        v += SMALL_HEIGHT * gaussian(x, y, cx, cy, SMALL_SIGMA)
    return v


def srgb_encode(v):
    return 12.92 * v if v <= 0.0031308 else 1.055 * v ** (1.0 / 2.4) - 0.055


def write_grey16_png(path, width, height, rows):
    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    raw = b"".join(b"\x00" + b"".join(struct.pack(">H", v) for v in row) for row in rows)
    header = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    Path(path).write_bytes(png)


def main():
    rows = [[round(65535 * srgb_encode(value(x, y))) for x in range(WIDTH)] for y in range(HEIGHT)]
    write_grey16_png(Path(__file__).with_name("two_scales.png"), WIDTH, HEIGHT, rows)


if __name__ == "__main__":
    main()
