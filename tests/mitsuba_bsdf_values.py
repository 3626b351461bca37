#!/usr/bin/env python3
"""Evaluate Mitsuba 3's `hair` BSDF (scalar_rgb) at fixed directions and fibre offsets h of both signs, and
write them to tests/data/mitsuba_hair_bsdf.csv, which `tests/mitsuba_bsdf.rs` holds our Chiang fibre to.

Not part of `cargo test` (it needs `pip install mitsuba`); rerun it to refresh the fixture:

    python3 tests/mitsuba_bsdf_values.py

Mitsuba's hair frame: the tangent is local y, the normal local z; a direction's azimuth is atan2(z, x), and the
offset h = sin γ comes from the camera-side direction (Mitsuba's `wi`): h = −cos φ_cam. We place the camera at
the azimuth that gives each h (facing the normal), the light at φ_cam + Δφ, and record
(θ_cam, θ_light, Δφ, h, σ_a, β_m, β_n, α°, f_R, f_G, f_B) with f the BSDF value (1/sr, no cosine).
"""
import itertools
import math
import pathlib

import mitsuba as mi

mi.set_variant("scalar_rgb")
OUT = pathlib.Path(__file__).resolve().parent / "data" / "mitsuba_hair_bsdf.csv"

FIBRES = [  # (σ_a RGB per unit radius, β_m, β_n, α degrees)
    ((0.06, 0.10, 0.20), 0.3, 0.3, 2.0),
    ((0.25, 0.60, 1.40), 0.2, 0.4, 3.0),
    ((0.02, 0.02, 0.03), 0.5, 0.6, 2.0),
]
THETA = [-1.2, -0.6, -0.15, 0.0, 0.3, 0.9]
DPHI = [0.0, 0.7, 1.6, 2.6, 3.1, -1.2, -2.4]
H = [-0.9, -0.4, 0.0, 0.4, 0.9]


def local(theta, phi):
    return mi.Vector3f(math.cos(theta) * math.cos(phi), math.sin(theta), math.cos(theta) * math.sin(phi))


def main():
    rows = []
    for sigma, bm, bn, alpha in FIBRES:
        bsdf = mi.load_dict({
            "type": "hair",
            "sigma_a": {"type": "rgb", "value": list(sigma)},
            "longitudinal_roughness": bm,
            "azimuthal_roughness": bn,
            "scale_tilt": alpha,
            "int_ior": 1.55,
            "ext_ior": 1.0,
        })
        ctx = mi.BSDFContext()
        for tc, tl, dphi, h in itertools.product(THETA, THETA, DPHI, H):
            phi_cam = math.acos(-h)  # h = −cos φ_cam, with sin φ_cam > 0 (the camera faces the normal)
            si = mi.SurfaceInteraction3f()
            si.wi = local(tc, phi_cam)
            si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
            f = bsdf.eval(ctx, si, local(tl, phi_cam + dphi))
            rows.append((tc, tl, dphi, h, *sigma, bm, bn, alpha, f[0], f[1], f[2]))
    OUT.parent.mkdir(exist_ok=True)
    with open(OUT, "w") as out:
        out.write("theta_cam,theta_light,dphi,h,sigma_r,sigma_g,sigma_b,beta_m,beta_n,alpha_deg,f_r,f_g,f_b\n")
        for r in rows:
            out.write(",".join(f"{x:.7g}" for x in r) + "\n")
    print(f"{len(rows)} values → {OUT}")


if __name__ == "__main__":
    main()
