#!/usr/bin/env python3
"""Path-tracer speed against Mitsuba 3 on one scene, side by side in one run, at the same sample count.

Not part of `cargo test` (it needs `pip install mitsuba numpy` and minutes of CPU). Usage:

    cargo build --release
    python3 tests/mitsuba_speed.py [--bin target/release/hair-lookdev] [--spp 1024] [--res 128]
                                   [--variant llvm_ad_rgb] [--scene assets/scenes/suite/blond_wavy_top.scene.ron]
                                   [--points 64]

The scene (default: 2000 wavy blond strands of 0.4 mm diameter, Chiang lobes, one directional light from above)
is rendered at `--res`² with `--points` points per strand, by `reference --method path` (one pass; the time is the
whole process: loading, BVH build, rendering, writing) and by Mitsuba's `path` integrator with unlimited depth on
the exported scene (the time includes loading the scene and the LLVM JIT, as a user would see it). Both images are
then compared over our hair mask, so the speed is of renders that agree. Prints both wall times and the ratio
Mitsuba / ours (> 1: ours is faster). Without Mitsuba installed it says so and exits 0.

Mitsuba's LLVM variants need LLVM ≥ 16 (Debian 12's LLVM 15 fails to compile its kernels, "Cannot select ...
fminimum"): `apt-get install libllvm19`; the script points Dr.Jit at /usr/lib/x86_64-linux-gnu/libLLVM-19.so
when that exists and DRJIT_LIBLLVM_PATH is unset.
"""
import argparse
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=str(ROOT / "target/release/hair-lookdev"))
    ap.add_argument("--scene", default=str(ROOT / "assets/scenes/suite/blond_wavy_top.scene.ron"))
    ap.add_argument("--res", type=int, default=128)
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--points", type=int, default=64)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    args = ap.parse_args()
    llvm19 = "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"
    if "DRJIT_LIBLLVM_PATH" not in os.environ and os.path.exists(llvm19):
        os.environ["DRJIT_LIBLLVM_PATH"] = llvm19
    try:
        import mitsuba as mi
        from mitsuba_compare import compare, write_pfm
        import numpy as np
    except ImportError as e:
        print(f"SKIPPED: Mitsuba 3 and numpy are needed for the comparison ({e}); `pip install mitsuba numpy`")
        return
    mi.set_variant(args.variant)

    tmp = pathlib.Path(tempfile.mkdtemp(prefix="hair-speed-"))
    src = pathlib.Path(args.scene).read_text()
    src, n_res = re.subn(r"resolution: \(\d+, \d+\)", f"resolution: ({args.res}, {args.res})", src)
    src, n_pts = re.subn(r"points_per_strand: \d+", f"points_per_strand: {args.points}", src)
    assert n_res == 1 and n_pts == 1, f"{args.scene}: needs one camera resolution and an inline procedural groom"
    scene = tmp / "speed.scene.ron"
    scene.write_text(src)
    ours = tmp / "ours.pfm"
    t0 = time.time()
    r = subprocess.run([args.bin, "reference", "--scene", scene, "--method", "path", "--spp", str(args.spp),
                        "--passes", "1", "--out", ours], check=True, capture_output=True, text=True)
    ours_s = time.time() - t0
    rays = re.search(r"mrays_per_s: (\S+)", r.stdout)

    xml = tmp / "speed.xml"
    subprocess.run([args.bin, "export", "--mitsuba", "--scene", scene, "--out", xml, "--spp", str(args.spp)],
                   check=True, capture_output=True)
    t0 = time.time()
    img = np.array(mi.render(mi.load_file(str(xml)), seed=1, spp=args.spp))
    mitsuba_s = time.time() - t0
    theirs = tmp / "mitsuba.pfm"
    write_pfm(theirs, img[:, :, :3])
    vs = compare(args.bin, str(ours), str(theirs), str(tmp / "ours.mask.png"))

    print(f"scene: {args.scene} at {args.res}², {args.points} points per strand, {args.spp} spp")
    print(f"ours_s: {ours_s:.1f}" + (f"  (mrays_per_s {rays.group(1)})" if rays else ""))
    print(f"mitsuba_s: {mitsuba_s:.1f}  ({args.variant}, including scene load and JIT)")
    print(f"speed_ratio: {mitsuba_s / ours_s:.2f}  (Mitsuba's time / ours; > 1: ours is faster)")
    print(f"agreement: rel_rmse {vs['rel_rmse']} bias {vs['bias']} over {vs['hair_pixels']} hair pixels")


if __name__ == "__main__":
    main()
