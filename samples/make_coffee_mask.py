#!/usr/bin/env python3
"""Writes coffee_mask.png, the foreground mask of coffee.png (cup, saucer and spoon).

The mask is the union of three shapes fitted to the photograph: the saucer's outline (an
ellipse fitted by least squares to its rim), the cup's rim (an ellipse) and the spoon's
handle (a capsule). Edges are anti-aliased by 4x4 supersampling. Standard library only:
    python3 samples/make_coffee_mask.py
"""

import math
import struct
import zlib
from pathlib import Path

WIDTH, HEIGHT = 600, 400
SUPERSAMPLING = 4

# (centre x, centre y, semi-axis a, semi-axis b, rotation of axis a in degrees)
SAUCER = (274.6, 224.9, 200.1, 163.4, 9.4)
CUP_RIM = (291.0, 111.0, 119.0, 94.0, -3.0)
# Spoon handle: segment end points and radius.
SPOON = ((413.0, 72.0), (392.0, 215.0), 10.0)


def in_ellipse(x, y, shape):
    cx, cy, a, b, degrees = shape
    t = math.radians(degrees)
    dx, dy = x - cx, y - cy
    u = dx * math.cos(t) + dy * math.sin(t)
    v = -dx * math.sin(t) + dy * math.cos(t)
    return (u / a) ** 2 + (v / b) ** 2 <= 1.0


def in_capsule(x, y, capsule):
    (x0, y0), (x1, y1), radius = capsule
    ex, ey = x1 - x0, y1 - y0
    t = max(0.0, min(1.0, ((x - x0) * ex + (y - y0) * ey) / (ex * ex + ey * ey)))
    px, py = x0 + t * ex, y0 + t * ey
    return (x - px) ** 2 + (y - py) ** 2 <= radius * radius


def coverage(px, py):
    inside = 0
    for j in range(SUPERSAMPLING):
        for i in range(SUPERSAMPLING):
            x = px + (i + 0.5) / SUPERSAMPLING
            y = py + (j + 0.5) / SUPERSAMPLING
            if in_ellipse(x, y, SAUCER) or in_ellipse(x, y, CUP_RIM) or in_capsule(x, y, SPOON):
                inside += 1
    return round(255 * inside / SUPERSAMPLING**2)


def write_grey_png(path, width, height, rows):
    raw = b"".join(b"\x00" + bytes(row) for row in rows)

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    path.write_bytes(png)


if __name__ == "__main__":
    rows = [[coverage(x, y) for x in range(WIDTH)] for y in range(HEIGHT)]
    write_grey_png(Path(__file__).with_name("coffee_mask.png"), WIDTH, HEIGHT, rows)
