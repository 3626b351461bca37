//! Our Chiang fibre against Mitsuba 3's `hair` BSDF at the same directions and fibre offsets h of both signs
//! (`tests/data/mitsuba_hair_bsdf.csv`, written by `tests/mitsuba_bsdf_values.py` from Mitsuba's own `eval`).
//! Mitsuba's `eval` returns S cos θ_light, as our `f_cos` does. A flipped sign of h, of the tilt α or of Δφ
//! moves the R and TRT lobes and fails this.

use glam::Vec3;
use hair_lookdev::fiber::ChiangLobes;
use hair_lookdev::fiber::chiang::Chiang;
use hair_lookdev::fiber::frame::FiberDir;

const FIXTURE: &str = include_str!("data/mitsuba_hair_bsdf.csv");

/// One fixture row: (θ_cam, θ_light, Δφ, h), the fibre, and Mitsuba's value.
struct Row {
    angles: [f32; 4],
    sigma_a: Vec3,
    lobes: ChiangLobes,
    mitsuba: Vec3,
}

fn rows() -> Vec<Row> {
    FIXTURE
        .lines()
        .skip(1)
        .map(|line| {
            let v: Vec<f32> = line.split(',').map(|x| x.parse().expect("a number")).collect();
            Row {
                angles: [v[0], v[1], v[2], v[3]],
                sigma_a: Vec3::new(v[4], v[5], v[6]),
                lobes: ChiangLobes {
                    beta_m: v[7],
                    beta_n: v[8],
                    alpha_deg: v[9],
                },
                mitsuba: Vec3::new(v[10], v[11], v[12]),
            }
        })
        .collect()
}

/// A sign convention turned the wrong way, to show that the fixture tells it apart.
#[derive(Clone, Copy, PartialEq)]
enum Flip {
    None,
    /// h → −h.
    Offset,
    /// α → −α.
    Tilt,
}

/// S cos θ_light of our fibre at a row's directions, with one convention optionally flipped.
fn ours(row: &Row, flip: Flip) -> Vec3 {
    let [tc, tl, dphi, h] = row.angles;
    let lobes = ChiangLobes {
        alpha_deg: if flip == Flip::Tilt { -1.0 } else { 1.0 } * row.lobes.alpha_deg,
        ..row.lobes.clone()
    };
    let fibre = Chiang::new(&lobes, row.sigma_a, 1.55);
    let h = if flip == Flip::Offset { -h } else { h };
    fibre.at(h, FiberDir::new(tc, 0.0)).f_cos(FiberDir::new(tl, dphi))
}

/// Σ|ours − Mitsuba| / Σ Mitsuba over all rows and channels.
fn relative_l1(flip: Flip) -> f32 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for row in rows() {
        num += (ours(&row, flip) - row.mitsuba).abs().element_sum() as f64;
        den += row.mitsuba.element_sum() as f64;
    }
    (num / den) as f32
}

#[test]
fn chiang_matches_mitsubas_hair_bsdf() {
    let rows = rows();
    assert_eq!(rows.len(), 3780, "the fixture is complete");
    let err = relative_l1(Flip::None);
    let worst = rows
        .iter()
        .map(|r| {
            let (a, b) = (ours(r, Flip::None), r.mitsuba);
            ((a - b).abs() / (b + Vec3::splat(1e-3 * b.max_element().max(1e-6)))).max_element()
        })
        .fold(0.0f32, f32::max);
    let (flip_h, flip_alpha) = (relative_l1(Flip::Offset), relative_l1(Flip::Tilt));
    eprintln!(
        "relative L1 {err:.2e}, worst row {worst:.2e}; with h flipped {flip_h:.3}, with α flipped {flip_alpha:.3}"
    );
    // Measured 0.19 % on average and 0.56 % at worst: Mitsuba's I0 (an 11-term series up to 12) and its log
    // form are themselves up to 0.5 % low for lobes of variance near 0.08 (checked against an exact I0).
    assert!(
        err < 4e-3 && worst < 0.01,
        "ours vs Mitsuba: relative L1 {err}, worst row {worst}"
    );
    assert!(flip_h > 0.1, "the fixture must tell the sign of h apart: {flip_h}");
    assert!(
        flip_alpha > 10.0 * err,
        "the fixture must tell the sign of α apart: {flip_alpha}"
    );
}
