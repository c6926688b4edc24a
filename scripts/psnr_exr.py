"""PSNR and mean ratio of two linear EXRs (run inside Blender, which reads EXR):

    blender -b -P scripts/psnr_exr.py -- TEST.exr REFERENCE.exr [FACTOR]

TEST is box-filtered down by FACTOR (default 1) first: `ambient render` at FACTOR× the size is the
supersampled image Cycles' one-pixel box filter gives. Peak 1; RGB over every pixel.
"""
import sys

import numpy
import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
test_path, ref_path = argv[0], argv[1]
factor = int(argv[2]) if len(argv) > 2 else 1


def load(path):
    img = bpy.data.images.load(path)
    w, h = img.size
    px = numpy.array(img.pixels[:], dtype=numpy.float64).reshape(h, w, 4)
    return px


test, ref = load(test_path), load(ref_path)
if factor > 1:
    h, w = test.shape[0] // factor, test.shape[1] // factor
    test = test[: h * factor, : w * factor].reshape(h, factor, w, factor, 4).mean(axis=(1, 3))
assert test.shape == ref.shape, (test.shape, ref.shape)
diff = test[..., :3] - ref[..., :3]
mse = float(numpy.mean(diff * diff))
psnr = 10 * numpy.log10(1.0 / mse) if mse > 0 else float("inf")
ratio = float(test[..., :3].mean() / ref[..., :3].mean())
print(f"PSNR {psnr:.2f} dB  mean ratio {ratio:.4f}  (test mean {test[..., :3].mean():.4f}, reference {ref[..., :3].mean():.4f})")
