#!/usr/bin/env python3
"""Hard cases for the bake against Embree that are not the dragon (docs/performance.md, "The bake";
docs/notebook/big-scenes.md#the-fits-ray-columns): writes into OUT (default target/hard)
  bunny-rough.glb  tests/data/bunny.glb subdivided three times (235k triangles) and displaced along
                   its normals by three octaves of sine noise: a rough scan;
  terrain.glb      a 320 x 320 height field with ridges (204k triangles): wide, mostly open;
  cage.glb         12^3 boxes of 192 triangles each on a grid (332k triangles): deep occlusion.
The noise has a fixed seed, so the files are the same on every run.
  scripts/hard_meshes.py [OUT]      (needs `pip install trimesh`)
"""
import os
import sys

import numpy as np
import trimesh

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "target", "hard")
os.makedirs(out, exist_ok=True)
rng = np.random.default_rng(7)

bunny = trimesh.load(os.path.join(root, "tests", "data", "bunny.glb"), force="mesh")
bunny.merge_vertices()
for _ in range(3):
    bunny = bunny.subdivide()
size = np.linalg.norm(bunny.extents)
v, n = bunny.vertices.copy(), bunny.vertex_normals
disp = np.zeros(len(v))
for k, amp in [(8, 0.004), (23, 0.002), (61, 0.001)]:
    dirs = rng.normal(size=(6, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    phase = rng.uniform(0, 2 * np.pi, 6)
    disp += amp * np.sum(np.sin(k / size * (v @ dirs.T) * 2 * np.pi + phase), axis=1) / 6**0.5
bunny.vertices = v + n * (disp * size)[:, None]
bunny.export(os.path.join(out, "bunny-rough.glb"))
print("bunny-rough", len(bunny.faces), "triangles")

N = 320
x, y = np.meshgrid(np.linspace(0, 1, N), np.linspace(0, 1, N))
h = np.zeros_like(x)
for k, amp in [(2, 0.15), (5, 0.08), (13, 0.03), (31, 0.012)]:
    h += amp * np.sin(2 * np.pi * (k * x + rng.uniform())) * np.cos(2 * np.pi * (k * y + rng.uniform()))
h += 0.25 * (np.abs(np.sin(7 * np.pi * x)) < 0.08)
verts = np.stack([x.ravel(), h.ravel(), y.ravel()], axis=1)
i = np.arange(N * N).reshape(N, N)
a, b, c, d = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, :-1].ravel(), i[1:, 1:].ravel()
faces = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])
terrain = trimesh.Trimesh(verts, faces, process=False)
terrain.export(os.path.join(out, "terrain.glb"))
print("terrain", len(terrain.faces), "triangles")

boxes = []
for ix in range(12):
    for iy in range(12):
        for iz in range(12):
            box = trimesh.creation.box(extents=[0.05, 0.05, 0.05]).subdivide().subdivide()
            box.apply_translation([ix * 0.08, iy * 0.08, iz * 0.08])
            boxes.append(box)
cage = trimesh.util.concatenate(boxes)
cage.export(os.path.join(out, "cage.glb"))
print("cage", len(cage.faces), "triangles")
