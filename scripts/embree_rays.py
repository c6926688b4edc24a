#!/usr/bin/env python3
"""Embree 4 on the bake's workload, for `ambient bake --stats` to be compared with.

For every vertex of a glTF mesh (as stored: no welding), K cosine-distributed directions about the
vertex normal, cast as occlusion rays from P + eps*N (eps = 1e-4 of the bounding diagonal, the
bake's default offset) to infinity. Embree (through the `embreex` package from PyPI) builds its
BVH first; only the casting is timed, on THREADS worker processes that each cast their share of
the vertices (embreex's `run` is one thread), started together after their scenes are built.

    pip install embreex trimesh
    python3 scripts/embree_rays.py MESH.glb [--rays 256] [--threads 2] [--repeat 3] [--mix cosine|bake]
        [--order file|morton]

The vertices are cast in the file's order, or with --order morton along a Morton curve over their
bounding box (10 bits an axis), the order `ambient bake` casts them in, so that consecutive vertices
are near each other in space; each process casts a contiguous share of that order.

Prints the rays, the unblocked fraction (with the cosine rays alone, the cosine-weighted visibility
averaged over vertices: the bake's mean V_c to within its different sampling; with --mix bake, the
mean of V_c and V_u) and Mrays/s per repeat.
"""
import argparse
import multiprocessing as mp
import time

import numpy as np
import trimesh


def directions(normals, k, seed, mix="cosine"):
    """k unit directions about each normal, float32: all cosine-distributed (Malley's method), or with
    mix="bake" the bake's own split, the first ceil(k/2) cosine-distributed and the other floor(k/2)
    uniform over the hemisphere."""
    rng = np.random.default_rng(seed)
    n = len(normals)
    u1 = rng.random((n, k), dtype=np.float32)
    u2 = rng.random((n, k), dtype=np.float32)
    phi = 2.0 * np.pi * u2
    # cos(theta) per ray: sqrt(1 - u) for the cosine density, u for the uniform one.
    z = np.sqrt(np.maximum(0.0, 1.0 - u1))
    if mix == "bake":
        kc = (k + 1) // 2
        z[:, kc:] = u1[:, kc:]
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    x, y = r * np.cos(phi), r * np.sin(phi)
    # An orthonormal basis per normal (Duff et al. 2017).
    nx, ny, nz = normals[:, 0:1], normals[:, 1:2], normals[:, 2:3]
    sign = np.where(nz >= 0.0, 1.0, -1.0).astype(np.float32)
    a = -1.0 / (sign + nz)
    b = nx * ny * a
    t = np.concatenate([1.0 + sign * nx * nx * a, sign * b, -sign * nx], axis=1)
    s = np.concatenate([b, sign + ny * ny * a, -ny], axis=1)
    d = x[..., None] * t[:, None, :] + y[..., None] * s[:, None, :] + z[..., None] * normals[:, None, :]
    return d.reshape(-1, 3).astype(np.float32)


def vertex_order(v, order):
    """The vertices' indices in the file's order, or sorted by the Morton code of their position
    quantised to 10 bits an axis over the bounding box (as `ambient bake` orders them)."""
    if order == "file":
        return np.arange(len(v))
    lo, hi = v.min(axis=0), v.max(axis=0)
    scale = 1023.0 / max(float((hi - lo).max()), np.finfo(np.float32).tiny)
    q = np.clip((v - lo) * scale, 0, 1023).astype(np.uint32)

    def spread(x):
        x = (x | (x << 16)) & 0x030000FF
        x = (x | (x << 8)) & 0x0300F00F
        x = (x | (x << 4)) & 0x030C30C3
        return (x | (x << 2)) & 0x09249249

    key = spread(q[:, 0]) | (spread(q[:, 1]) << 1) | (spread(q[:, 2]) << 2)
    return np.argsort(key, kind="stable")


def worker(args):
    path, lo, hi, k, mix, order, repeat, barrier, out = args
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh

    mesh = trimesh.load(path, force="mesh", process=False)
    v = np.asarray(mesh.vertices, dtype=np.float32)
    nrm = np.asarray(mesh.vertex_normals, dtype=np.float32)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-30)
    eps = 1e-4 * float(np.linalg.norm(mesh.bounds[1] - mesh.bounds[0]))
    scene = rtcs.EmbreeScene()
    TriangleMesh(scene, v[np.asarray(mesh.faces)])
    share = vertex_order(v, order)[lo:hi]
    dirs = directions(nrm[share], k, seed=lo, mix=mix)
    origins = np.repeat(v[share] + eps * nrm[share], k, axis=0)
    # Warm-up (the BVH is built lazily on the first query in some versions).
    scene.run(origins[:1024], dirs[:1024], query="OCCLUDED")
    for _ in range(repeat):
        barrier.wait()
        start = time.perf_counter()
        hit = scene.run(origins, dirs, query="OCCLUDED")
        out.put((time.perf_counter() - start, len(dirs), int(np.count_nonzero(np.asarray(hit) < 0))))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mesh")
    p.add_argument("--rays", type=int, default=256)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--mix", choices=["cosine", "bake"], default="cosine",
                   help="all rays cosine-distributed, or the bake's half cosine, half uniform")
    p.add_argument("--order", choices=["file", "morton"], default="file",
                   help="cast the vertices in the file's order or along a Morton curve, as the bake does")
    a = p.parse_args()
    count = len(trimesh.load(a.mesh, force="mesh", process=False).vertices)
    cuts = np.linspace(0, count, a.threads + 1).astype(int)
    barrier, out = mp.Barrier(a.threads), mp.Queue()
    procs = [
        mp.Process(target=worker, args=((a.mesh, int(cuts[i]), int(cuts[i + 1]), a.rays, a.mix, a.order, a.repeat, barrier, out),))
        for i in range(a.threads)
    ]
    for pr in procs:
        pr.start()
    print(f"{a.mesh}: {count} vertices, {a.rays} rays each ({a.mix}, {a.order} order), {a.threads} processes")
    for r in range(a.repeat):
        parts = [out.get() for _ in range(a.threads)]
        wall = max(t for t, _, _ in parts)
        rays = sum(n for _, n, _ in parts)
        free = sum(f for _, _, f in parts)
        print(f"repeat {r + 1}: {rays} rays in {wall:.2f} s: {rays / wall / 1e6:.2f} Mrays/s, unblocked {free / rays:.4f}")
    for pr in procs:
        pr.join()


if __name__ == "__main__":
    main()
