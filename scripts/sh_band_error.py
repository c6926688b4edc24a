#!/usr/bin/env python3
"""How fast the blocked light's SH truncation error falls, band by band (docs/design.md §7).

For up to 1 200 vertices whose V_c is below 0.9 (from `ambient bake --npz`), 2 048 cosine rays
each are cast with Embree into the baked glTF (`ambient bake --gltf-out`, world space); the exact
blocked irradiance `∫_blocked L cos` of an equirectangular map turned by DEG (the project's
convention) is compared with `π Σ_{l ≤ L} B_lm L_lm`, both from the same rays, for L = 1…8. The
basis is scipy's (any orthonormal real basis gives the same band-limited sums). Prints the RMS
error over the vertices, relative to their mean unoccluded irradiance.

    pip install embreex trimesh scipy OpenEXR
    ambient bake SCENE --npz B.npz --gltf-out B.glb
    python3 scripts/sh_band_error.py MAP.exr DEG B.npz B.glb
"""
import sys

import numpy as np
import OpenEXR
import trimesh
import embreex.rtcore_scene as rtcs
import embreex.mesh_construction as mc
from scipy.special import sph_harm_y


def load(path):
    with OpenEXR.File(path) as f:
        ch = f.channels()
        if "RGBA" in ch:
            return np.asarray(ch["RGBA"].pixels, dtype=np.float64)[..., :3]
        if "RGB" in ch:
            return np.asarray(ch["RGB"].pixels, dtype=np.float64)
        return np.stack([np.asarray(ch[c].pixels, dtype=np.float64) for c in "RGB"], -1)


def real_sh(lmax, d):
    theta = np.arccos(np.clip(d[..., 1], -1, 1))
    phi = np.arctan2(d[..., 2], d[..., 0])
    out = []
    for l in range(lmax + 1):
        for m in range(-l, l + 1):
            y = sph_harm_y(l, abs(m), theta, phi)
            out.append(np.sqrt(2) * (-1) ** m * (y.real if m > 0 else y.imag) if m else y.real)
    return np.stack(out, -1)


def main():
    env_path, deg, npz_path, glb_path = sys.argv[1], float(sys.argv[2]), sys.argv[3], sys.argv[4]
    rng = np.random.default_rng(1)
    img = np.nan_to_num(np.maximum(load(env_path), 0))
    h, w, _ = img.shape
    f = max(1, w // 512)
    img = img[: h // f * f, : w // f * f].reshape(h // f, f, w // f, f, 3).mean((1, 3))
    h, w, _ = img.shape
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))

    def turned_back(d):  # a world direction to where the unturned map is read
        return np.stack([c * d[..., 0] - s * d[..., 2], d[..., 1], s * d[..., 0] + c * d[..., 2]], -1)

    def radiance(d):
        u = 0.5 + np.arctan2(d[..., 2], d[..., 0]) / (2 * np.pi)
        v = np.arccos(np.clip(d[..., 1], -1, 1)) / np.pi
        return img[np.clip((v * h).astype(int), 0, h - 1), (u * w).astype(int) % w]

    lmax = 8
    j, i = np.meshgrid(np.arange(w), np.arange(h))
    th, ph = (i + 0.5) / h * np.pi, ((j + 0.5) / w - 0.5) * 2 * np.pi
    dirs = np.stack([np.sin(th) * np.cos(ph), np.cos(th), np.sin(th) * np.sin(ph)], -1).reshape(-1, 3)
    dom = ((np.pi / h) * (2 * np.pi / w) * np.sin(th)).reshape(-1, 1)
    coeffs = (real_sh(lmax, dirs) * dom).T @ img.reshape(-1, 3)

    mesh = trimesh.load(glb_path, force="mesh")
    v, t = np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.int32)
    scene = rtcs.EmbreeScene()
    mc.TriangleMesh(scene, v[t])
    bake = np.load(npz_path)
    pos, nor = bake["position"], bake["normal"]
    diag = np.linalg.norm(pos.max(0) - pos.min(0))
    pick = np.nonzero(bake["v_c"] < 0.9)[0]
    pick = rng.choice(pick, min(1200, len(pick)), replace=False)
    n_rays, bands = 2048, (1, 2, 3, 4, 5, 6, 8)
    sums = {b: [] for b in bands}
    exact, open_sky = [], []
    for k in pick:
        n = nor[k] / np.linalg.norm(nor[k])
        a = np.cross(n, [1, 0, 0] if abs(n[0]) < 0.9 else [0, 1, 0])
        a /= np.linalg.norm(a)
        b = np.cross(n, a)
        u1, u2 = (np.arange(n_rays) + rng.random(n_rays)) / n_rays, rng.random(n_rays)
        r, phi = np.sqrt(u1), 2 * np.pi * u2
        d = (r * np.cos(phi))[:, None] * a + (r * np.sin(phi))[:, None] * b + np.sqrt(1 - u1)[:, None] * n
        o = np.repeat((pos[k] + n * 1e-4 * diag)[None], n_rays, 0).astype(np.float32)
        blocked = (scene.run(o, d.astype(np.float32)) >= 0)[:, None]
        back = turned_back(d)
        lr = radiance(back)
        exact.append(np.pi * (lr * blocked).mean(0))
        open_sky.append(np.pi * lr.mean(0))
        y = real_sh(lmax, back)
        for band in bands:
            sums[band].append(np.pi * ((y[:, : (band + 1) ** 2] @ coeffs[: (band + 1) ** 2]) * blocked).mean(0))
    exact, e0 = np.array(exact), np.array(open_sky).mean()
    print(f"{len(pick)} vertices, mean unoccluded irradiance {e0:.4f}, mean blocked {exact.mean():.4f}")
    for band in bands:
        err = np.array(sums[band]) - exact
        rms = np.sqrt((err**2).mean())
        print(f"bands 0-{band}: RMS error {rms:.4f} ({rms / e0:.1%} of the mean), bias {err.mean():+.4f}")


if __name__ == "__main__":
    main()
