#!/usr/bin/env python3
"""Writes the attack graphs of this folder (each once made the binary lose a file, hang or
grow without bound; the tests in `../hostile.rs` run them). Run from this folder after
changing one; the files are committed so that the tests need no Python."""

IMAGE = '(id: "photo", kind: "image_input", params: {"path": "builtin:samples/coffee.png"})'


def write(name, text):
    """Writes `text` with the photograph as the graph input `image`, so that `batch` can
    feed it too."""
    top = text.index("\n    outputs:")
    text = text[:top] + '\n    inputs: [(name: "image", node: "photo")],' + text[top:]
    with open(name, "w") as f:
        f.write(text)


def output_name(name, file):
    write(file, f"""// A graph output whose name is a path: run once wrote OUT_DIR/{name}.png outside OUT_DIR.
(
    version: 1,
    nodes: [
        {IMAGE},
        (id: "small", kind: "resize", params: {{"scale": 0.05}}),
    ],
    edges: [(from: "photo.image", to: "small.input")],
    outputs: [(name: "{name}", port: "small.output")],
)
""")


def nested_groups(levels=15, fan=4):
    """Group g1 uses g2 `fan` times, g2 uses g3 ..., g{levels} is one blur: fan**levels
    nodes once expanded, in a file of a few kilobytes."""
    groups = []
    for level in range(1, levels + 1):
        if level == levels:
            nodes = ['(id: "in", kind: "image_input")',
                     '(id: "n0", kind: "gaussian_blur")']
            edges = ['(from: "in.image", to: "n0.input")']
            last = "n0"
        else:
            nodes = ['(id: "in", kind: "image_input")']
            edges = []
            previous = "in.image"
            for i in range(fan):
                nodes.append(f'(id: "n{i}", kind: "g{level + 1}")')
                edges.append(f'(from: "{previous}", to: "n{i}.image")')
                previous = f"n{i}.out"
            last = f"n{fan - 1}"
        port = "output" if level == levels else "out"
        groups.append(f'''        "g{level}": (
            version: 1,
            nodes: [{", ".join(nodes)}],
            edges: [{", ".join(edges)}],
            inputs: [(name: "image", node: "in")],
            outputs: [(name: "out", port: "{last}.{port}")],
        ),''')
    body = "\n".join(groups)
    write("nested_groups.ron", f"""// {levels} nested groups, each using the next {fan} times: {fan}**{levels} nodes expanded.
(
    version: 1,
    nodes: [
        {IMAGE},
        (id: "top", kind: "g1"),
    ],
    edges: [(from: "photo.image", to: "top.image")],
    outputs: [(name: "result", port: "top.out")],
    groups: {{
{body}
    }},
)
""")


def self_recursive_group():
    write("self_recursive_group.ron", """// A group that uses itself.
(
    version: 1,
    nodes: [
        """ + IMAGE + """,
        (id: "top", kind: "loop"),
    ],
    edges: [(from: "photo.image", to: "top.image")],
    outputs: [(name: "result", port: "top.out")],
    groups: {
        "loop": (
            version: 1,
            nodes: [(id: "in", kind: "image_input"), (id: "again", kind: "loop")],
            edges: [(from: "in.image", to: "again.image")],
            inputs: [(name: "image", node: "in")],
            outputs: [(name: "out", port: "again.out")],
        ),
    },
)
""")


def chain(length=10000):
    """A chain of `length` blurs on a small image: every output held, 4.8 GB, before."""
    nodes = [IMAGE, '(id: "small", kind: "resize", params: {"scale": 0.3333})']
    edges = ['(from: "photo.image", to: "small.input")']
    previous = "small.output"
    for i in range(length):
        nodes.append(f'(id: "b{i}", kind: "gaussian_blur", params: {{"sigma": 0.5}})')
        edges.append(f'(from: "{previous}", to: "b{i}.input")')
        previous = f"b{i}.output"
    write("chain_10k.ron", "// A chain of %d blurs on a 200x133 image.\n(\n    version: 1,\n"
          "    nodes: [\n        %s,\n    ],\n    edges: [\n        %s,\n    ],\n"
          "    outputs: [(name: \"result\", port: \"%s\")],\n)\n"
          % (length, ",\n        ".join(nodes), ",\n        ".join(edges), previous))


def group_image_output():
    write("group_image_output.ron", """// An image-output node inside a group, with an absolute path: it was never checked, and never wrote.
(
    version: 1,
    nodes: [
        """ + IMAGE + """,
        (id: "top", kind: "saver"),
    ],
    edges: [(from: "photo.image", to: "top.image")],
    outputs: [(name: "result", port: "top.out")],
    groups: {
        "saver": (
            version: 1,
            nodes: [
                (id: "in", kind: "image_input"),
                (id: "small", kind: "resize", params: {"scale": 0.05}),
                (id: "save", kind: "image_output", params: {"path": "/tmp/warpgraph-attack/inside_group.png"}),
            ],
            edges: [(from: "in.image", to: "small.input"), (from: "small.output", to: "save.image")],
            inputs: [(name: "image", node: "in")],
            outputs: [(name: "out", port: "small.output")],
        ),
    },
)
""")


output_name("../../escape", "output_name_parent.ron")
output_name("/tmp/warpgraph-attack/precious", "output_name_absolute.ron")
nested_groups()
self_recursive_group()
chain()
group_image_output()
