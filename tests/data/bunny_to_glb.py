#!/usr/bin/env python3
"""Converts the Stanford bunny of the npm package `bunny` (Mikola Lysenko's copy of the Stanford 3D
Scanning Repository's reconstruction, 2503 vertices, 4968 triangles) to tests/data/bunny.glb.

    npm pack bunny && tar xzf bunny-1.0.1.tgz && python3 tests/data/bunny_to_glb.py package/index.js

A real scanned mesh for the loader and bake tests: no normals (the loader generates them), u16 indices.
The scan is © Stanford University, free for research use; see https://graphics.stanford.edu/data/3Dscanrep/.
"""
import json
import re
import struct
import sys


def main(src, out="tests/data/bunny.glb"):
    text = open(src).read()
    arrays = dict(re.findall(r"exports\.(\w+)\s*=\s*(\[.*?\]\])", text, re.S))
    positions = json.loads(arrays["positions"])
    cells = json.loads(arrays["cells"])
    # Outward winding check: the signed volume of a closed, outward-wound mesh is positive.
    vol = 0.0
    for a, b, c in cells:
        (ax, ay, az), (bx, by, bz), (cx, cy, cz) = positions[a], positions[b], positions[c]
        vol += (ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)) / 6.0
    if vol < 0:
        cells = [[a, c, b] for a, b, c in cells]
    pos = b"".join(struct.pack("<3f", *p) for p in positions)
    idx = b"".join(struct.pack("<3H", *c) for c in cells)
    idx += b"\0" * (-len(idx) % 4)
    lo = [min(p[k] for p in positions) for k in range(3)]
    hi = [max(p[k] for p in positions) for k in range(3)]
    doc = {
        "asset": {"version": "2.0", "generator": "ambient tests/data/bunny_to_glb.py"},
        "buffers": [{"byteLength": len(pos) + len(idx)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(pos), "target": 34962},
            {"buffer": 0, "byteOffset": len(pos), "byteLength": 6 * len(cells), "target": 34963},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(positions), "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5123, "count": 3 * len(cells), "type": "SCALAR"},
        ],
        "meshes": [{"name": "bunny", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "nodes": [{"mesh": 0, "name": "bunny"}],
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    }
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    binary = pos + idx
    total = 12 + 8 + len(js) + 8 + len(binary)
    with open(out, "wb") as f:
        f.write(struct.pack("<4sII", b"glTF", 2, total))
        f.write(struct.pack("<I4s", len(js), b"JSON") + js)
        f.write(struct.pack("<I4s", len(binary), b"BIN\0") + binary)
    print(f"{out}: {len(positions)} vertices, {len(cells)} triangles, signed volume {abs(vol):.3f}"
          f" ({'flipped' if vol < 0 else 'kept'} winding)")


if __name__ == "__main__":
    main(*sys.argv[1:])
