"""Writes the textured test asset of docs/verification.md's Cycles table: a 4 × 4 floor (40 × 40
quads) with a 64² checker of 8-texel squares repeated twice, and a unit box (10 × 10 quads a face)
with a 32² colour ramp tinted by a base-colour factor. `--white` drops the textures (white
materials); `--nearest` samples them with NEAREST filters.

    python3 scripts/checker_box.py OUT_DIR [--white] [--nearest]   # OUT_DIR/asset.gltf, .bin, .png
"""
import json
import os
import struct
import sys
import zlib

out = sys.argv[1]
white, nearest = "--white" in sys.argv, "--nearest" in sys.argv
os.makedirs(out, exist_ok=True)


def png(w, h, f):
    raw = b"".join(b"\x00" + bytes(sum((list(f(x, y)) for x in range(w)), [])) for y in range(h))

    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


with open(os.path.join(out, "checker.png"), "wb") as f:
    f.write(png(64, 64, lambda x, y: (220, 190, 70, 255) if ((x // 8) + (y // 8)) % 2 == 0 else (40, 90, 170, 255)))
with open(os.path.join(out, "grad.png"), "wb") as f:
    f.write(png(32, 32, lambda x, y: (int(255 * x / 31), 80, int(255 * y / 31), 255)))
binary, views, accessors = bytearray(), [], []


def add(data, fmt, comp, count, typ, extra=None):
    while len(binary) % 4:
        binary.append(0)
    b = struct.pack("<%d%s" % (len(data), fmt), *data)
    views.append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(b)})
    binary.extend(b)
    a = {"bufferView": len(views) - 1, "componentType": comp, "count": count, "type": typ}
    a.update(extra or {})
    accessors.append(a)
    return len(accessors) - 1


def grid(n, f):
    P, U, I = [], [], []
    for j in range(n + 1):
        for i in range(n + 1):
            p, uv = f(i / n, j / n)
            P += p
            U += uv
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            I += [a, a + n + 1, a + n + 2, a, a + n + 2, a + 1]
    return P, U, I


def prim(P, U, I, mat):
    n = len(P) // 3
    xs, ys, zs = P[0::3], P[1::3], P[2::3]
    pa = add(P, "f", 5126, n, "VEC3", {"min": [min(xs), min(ys), min(zs)], "max": [max(xs), max(ys), max(zs)]})
    ua = add(U, "f", 5126, n, "VEC2")
    ia = add(I, "I", 5125, len(I), "SCALAR")
    return {"attributes": {"POSITION": pa, "TEXCOORD_0": ua}, "indices": ia, "material": mat}


meshes = [{"primitives": [prim(*grid(40, lambda u, v: ([-2 + 4 * u, 0, -2 + 4 * v], [2 * u, 2 * v])), 0)]}]
allP, allU, allI = [], [], []
h, c = 0.5, (0.3, 0.5, -0.2)
for axis in range(3):
    for s in (-1, 1):
        o = [c[0] - h, c[1] - h, c[2] - h]
        o[axis] = c[axis] + s * h
        du, dv = [0, 0, 0], [0, 0, 0]
        du[(axis + 1) % 3], dv[(axis + 2) % 3] = 2 * h, 2 * h
        P, U, I = grid(10, lambda u, v: ([o[k] + du[k] * u + dv[k] * v for k in range(3)], [u, v]))
        normal = [dv[1] * du[2] - dv[2] * du[1], dv[2] * du[0] - dv[0] * du[2], dv[0] * du[1] - dv[1] * du[0]]
        if normal[axis] * s < 0:
            I = [I[i + k] for i in range(0, len(I), 3) for k in (0, 2, 1)]
        base = len(allP) // 3
        allP += P
        allU += U
        allI += [i + base for i in I]
meshes.append({"primitives": [prim(allP, allU, allI, 1)]})
materials = [
    {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0}},
    {"pbrMetallicRoughness": {"baseColorTexture": {"index": 1}, "baseColorFactor": [1, 0.9, 0.8, 1], "metallicFactor": 0}},
]
doc = {
    "asset": {"version": "2.0"},
    "scene": 0,
    "scenes": [{"nodes": [0, 1]}],
    "nodes": [{"mesh": 0}, {"mesh": 1}],
    "meshes": meshes,
    "materials": materials,
    "textures": [{"source": 0}, {"source": 1}],
    "images": [{"uri": "checker.png"}, {"uri": "grad.png"}],
    "buffers": [{"byteLength": len(binary), "uri": "asset.bin"}],
    "bufferViews": views,
    "accessors": accessors,
}
if nearest:
    doc["samplers"] = [{"magFilter": 9728, "minFilter": 9728}]
    for t in doc["textures"]:
        t["sampler"] = 0
if white:
    for m in materials:
        m["pbrMetallicRoughness"].pop("baseColorTexture")
        m["pbrMetallicRoughness"]["baseColorFactor"] = [1, 1, 1, 1]
    del doc["textures"], doc["images"]
with open(os.path.join(out, "asset.bin"), "wb") as f:
    f.write(binary)
with open(os.path.join(out, "asset.gltf"), "w") as f:
    json.dump(doc, f)
