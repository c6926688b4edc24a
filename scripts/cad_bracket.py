"""Writes the coarse CAD test part of docs/verification.md: a 6 × 6 floor of two triangles, a base
plate with an upright and a block on it, every face its own four vertices (hard edges), 76
vertices in all — the kind of mesh whose long faces cannot show the darkening where they meet.

    python3 scripts/cad_bracket.py OUT_DIR      # writes OUT_DIR/cad.gltf and OUT_DIR/cad.bin
"""
import json
import os
import struct
import sys

out = sys.argv[1]
P, I = [], []


def quad(a, b, c, d):
    base = len(P) // 3
    for v in (a, b, c, d):
        P.extend(v)
    I.extend([base, base + 1, base + 2, base, base + 2, base + 3])


def box(lo, hi):
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    quad((x0, y1, z0), (x0, y1, z1), (x1, y1, z1), (x1, y1, z0))
    quad((x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1))
    quad((x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1))
    quad((x1, y0, z0), (x0, y0, z0), (x0, y1, z0), (x1, y1, z0))
    quad((x1, y0, z1), (x1, y0, z0), (x1, y1, z0), (x1, y1, z1))
    quad((x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0))


quad((-3, 0, -3), (-3, 0, 3), (3, 0, 3), (3, 0, -3))
box((-1.5, 0, -1.0), (1.5, 0.3, 1.0))
box((-1.5, 0.3, -1.0), (-1.1, 1.6, 1.0))
box((0.2, 0.3, -0.3), (0.8, 0.9, 0.3))
data = struct.pack("<%df" % len(P), *P) + struct.pack("<%dI" % len(I), *I)
n = len(P) // 3
xs, ys, zs = P[0::3], P[1::3], P[2::3]
doc = {
    "asset": {"version": "2.0"},
    "scene": 0,
    "scenes": [{"nodes": [0]}],
    "nodes": [{"mesh": 0}],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
    "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.55, 0.3, 1], "metallicFactor": 0}}],
    "buffers": [{"byteLength": len(data), "uri": "cad.bin"}],
    "bufferViews": [
        {"buffer": 0, "byteOffset": 0, "byteLength": len(P) * 4},
        {"buffer": 0, "byteOffset": len(P) * 4, "byteLength": len(I) * 4},
    ],
    "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
         "min": [min(xs), min(ys), min(zs)], "max": [max(xs), max(ys), max(zs)]},
        {"bufferView": 1, "componentType": 5125, "count": len(I), "type": "SCALAR"},
    ],
}
os.makedirs(out, exist_ok=True)
with open(os.path.join(out, "cad.bin"), "wb") as f:
    f.write(data)
with open(os.path.join(out, "cad.gltf"), "w") as f:
    json.dump(doc, f)
