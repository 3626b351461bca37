#!/usr/bin/env python3
"""Validate the path tracer against Mitsuba 3 (scalar_rgb, `hair` BSDF, `bsplinecurve`) on shipped scenes.

Not part of `cargo test` (it needs `pip install mitsuba numpy` and minutes of CPU). Usage:

    cargo build --release
    python3 tests/mitsuba_compare.py [--bin target/release/hair-lookdev] [--res 128] [--spp 64]
                                     [--scenes blond_front blond_back brown_side] [--points 128]

Each scene's groom is grown with `--points` points per strand (default 128: a B-spline through the shipped
32 is visibly smoother than the polyline we trace). For each scene it renders a smaller copy (`--res`²)
twice with each renderer (seeds 1 and 2), then prints relative RMSE over hair pixels (our coverage mask) of ours vs Mitsuba, and the noise floor of each renderer
(seed 1 vs seed 2 of the same renderer, which is √2 × one render's noise). If both renderers agree, ours vs
Mitsuba ≈ √((floor_ours² + floor_mitsuba²)/2); the excess over that is the disagreement. The mean of both
seeds is compared too (half the noise).
"""
import argparse
import pathlib
import re
import subprocess
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent


def write_pfm(path, img):
    h, w, _ = img.shape
    with open(path, "wb") as f:
        f.write(f"PF\n{w} {h}\n-1.0\n".encode())
        f.write(np.ascontiguousarray(img[::-1], dtype="<f4").tobytes())


def read_pfm(path):
    data = open(path, "rb").read()
    parts = data.split(b"\n", 3)
    w, h = map(int, parts[1].split())
    return np.frombuffer(parts[3], dtype="<f4", count=w * h * 3).reshape(h, w, 3)[::-1]


def binned_rel_rmse(a, b, mask, k):
    """Relative RMSE over k×k blocks (mean radiance per block) whose mean coverage is ≥ 0.5."""
    h, w = (a.shape[0] // k) * k, (a.shape[1] // k) * k
    blk = lambda x: x[:h, :w].reshape(h // k, k, w // k, k, -1).mean(axis=(1, 3))
    m = blk(mask[..., None])[..., 0] >= 0.5
    da, db = blk(a)[m], blk(b)[m]
    return float(np.sqrt(np.mean((da - db) ** 2)) / np.mean(db))


def compare(binary, a, b, mask):
    out = subprocess.run([binary, "compare", a, b, "--mask", mask], check=True, capture_output=True, text=True).stdout
    return dict(line.split(": ", 1) for line in out.strip().splitlines())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=str(ROOT / "target/release/hair-lookdev"))
    ap.add_argument("--res", type=int, default=128)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--scenes", nargs="+", default=["blond_front", "blond_back", "brown_side"])
    ap.add_argument("--points", type=int, default=128,
                    help="points per strand of the compared groom (the shipped 32 make Mitsuba's B-spline a visibly "
                         "smoother curve than our polyline; at 128 the two agree within 1 %% in wave amplitude)")
    args = ap.parse_args()
    import mitsuba as mi

    mi.set_variant("scalar_rgb")
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="hair-mitsuba-"))
    print(f"work dir: {tmp}")
    groom = (ROOT / "assets/grooms/default.groom.ron").read_text()
    groom, found = re.subn(r"points_per_strand: \d+", f"points_per_strand: {args.points}", groom)
    assert found == 1, "default.groom.ron has no points_per_strand to replace"
    (tmp / "default.groom.ron").write_text(groom)
    for name in args.scenes:
        src = (ROOT / "assets/scenes" / f"{name}.scene.ron").read_text()
        src = re.sub(r"resolution: \(\d+, \d+\)", f"resolution: ({args.res}, {args.res})", src)
        assert "../grooms/default.groom.ron" in src, f"{name} does not use the default groom"
        src = src.replace("../grooms/default.groom.ron", str(tmp / "default.groom.ron")).replace("../presets", str(ROOT / "assets/presets"))
        scene = tmp / f"{name}.scene.ron"
        scene.write_text(src)
        ours = []
        for seed in (1, 2):
            out = tmp / f"{name}.ours{seed}.pfm"
            r = subprocess.run([args.bin, "reference", "--scene", scene, "--method", "path", "--spp", str(args.spp),
                                "--seed", str(seed), "--passes", "1", "--out", out], check=True, capture_output=True, text=True)
            wall = re.search(r"wall_s: (\S+)", r.stdout).group(1)
            ours.append(out)
        subprocess.run([args.bin, "export", "--mitsuba", "--scene", scene, "--out", tmp / f"{name}.xml",
                        "--spp", str(args.spp)], check=True)
        mis = []
        import time
        t0 = time.time()
        for seed in (1, 2):
            img = np.array(mi.render(mi.load_file(str(tmp / f"{name}.xml")), seed=seed, spp=args.spp))
            out = tmp / f"{name}.mitsuba{seed}.pfm"
            write_pfm(out, img[:, :, :3])
            mis.append(out)
        mi_wall = (time.time() - t0) / 2
        for tag, files in (("ours", ours), ("mitsuba", mis)):
            mean = (read_pfm(files[0]).astype(np.float64) + read_pfm(files[1])) / 2
            write_pfm(tmp / f"{name}.{tag}_mean.pfm", mean.astype(np.float32))
        mask = str(tmp / f"{name}.ours1.mask.png")
        c = lambda a, b: compare(args.bin, str(a), str(b), mask)
        vs = c(ours[0], mis[0])
        fo, fm = c(ours[0], ours[1]), c(mis[0], mis[1])
        mean = c(tmp / f"{name}.ours_mean.pfm", tmp / f"{name}.mitsuba_mean.pfm")
        expected = ((float(fo["rel_rmse"]) ** 2 + float(fm["rel_rmse"]) ** 2) / 2) ** 0.5
        print(f"{name}: {args.res}² {args.spp} spp, {args.points} points per strand, hair px {vs['hair_pixels']}, ours {wall} s, mitsuba {mi_wall:.1f} s")
        print(f"  ours vs mitsuba   rel_rmse {vs['rel_rmse']} (rgb {vs['rel_rmse_rgb']}) bias {vs['bias']} (rgb {vs['bias_rgb']})")
        print(f"  noise floors      ours {fo['rel_rmse']}  mitsuba {fm['rel_rmse']}  -> pure-noise expectation {expected:.5f}")
        print(f"  2-seed means      rel_rmse {mean['rel_rmse']} bias {mean['bias']} mean_rel_error {mean['mean_rel_error']}")
        cov = np.array(mi.Bitmap(mask), dtype=np.float64)
        cov = (cov[..., 0] if cov.ndim == 3 else cov) / (255.0 if cov.max() > 1.0 else 1.0)
        o1, o2, m1, m2 = (read_pfm(f).astype(np.float64) for f in (*ours, *mis))
        for k in (4, 8):
            print(f"  {k}×{k} blocks       ours vs mitsuba {binned_rel_rmse(o1, m1, cov, k):.5f}  floors ours "
                  f"{binned_rel_rmse(o1, o2, cov, k):.5f} mitsuba {binned_rel_rmse(m1, m2, cov, k):.5f}")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
