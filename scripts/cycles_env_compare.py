"""The environment-lighting check against Cycles (run inside Blender, which reads EXR):

    blender -b -P scripts/cycles_env_compare.py -- LAMBERT.exr LAMBERT_AO.exr CYCLES.exr FACTOR

LAMBERT and LAMBERT_AO are `ambient render --model lambert|lambert-ao --env …` at FACTOR× the size
of CYCLES (box-filtered down by FACTOR first, the supersampled image Cycles' one-pixel box filter
gives). Prints each one's PSNR with the peak at Cycles' 99.9th percentile, the mean ratio, the RMSE,
and the ratio of lambert's RMSE to lambert-ao's. RGB over every pixel.
"""
import sys

import numpy
import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
lambert_path, ao_path, ref_path, factor = argv[0], argv[1], argv[2], int(argv[3])


def load(path, factor=1):
    img = bpy.data.images.load(path)
    w, h = img.size
    px = numpy.array(img.pixels[:], dtype=numpy.float64).reshape(h, w, 4)
    if factor > 1:
        h, w = h // factor, w // factor
        px = px[: h * factor, : w * factor].reshape(h, factor, w, factor, 4).mean(axis=(1, 3))
    return px


ref = load(ref_path)
peak = float(numpy.percentile(ref[..., :3], 99.9))
rmse = {}
for name, path in (("lambert", lambert_path), ("lambert-ao", ao_path)):
    test = load(path, factor)
    assert test.shape == ref.shape, (test.shape, ref.shape)
    diff = test[..., :3] - ref[..., :3]
    rmse[name] = float(numpy.sqrt(numpy.mean(diff * diff)))
    psnr = 20 * numpy.log10(peak / rmse[name])
    ratio = float(test[..., :3].mean() / ref[..., :3].mean())
    print(f"{name:11s} PSNR {psnr:.2f} dB (peak {peak:.4f})  mean ratio {ratio:.4f}  RMSE {rmse[name]:.5f}")
print(f"RMSE ratio lambert / lambert-ao {rmse['lambert'] / rmse['lambert-ao']:.3f}")
