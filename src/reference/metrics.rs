//! Error of a render against a reference over hair pixels, in linear radiance.
//!
//! Hair pixels are those whose coverage (fraction of camera rays that hit a fibre, written by the renderers as
//! `<out>.mask.png`) is at least [`MASK_THRESHOLD`]. A fibre is a tenth of a pixel wide at the shipped
//! cameras, so coverage is a density: the threshold keeps the hair mass and drops the stray-strand fringe,
//! whose pixels are mostly background. Over the N mask pixels p, per channel c, with a the test and b the
//! reference:
//! ```text
//! relative RMSE    = √(Σ_p (a − b)² / N) / (Σ_p b / N)     (RMSE normalised by the mean reference)
//! mean rel. error  = Σ_p |a − b| / Σ_p b                    (mean absolute error, same normalisation)
//! bias             = Σ_p (a − b) / Σ_p b                    (signed: < 0 means too dark)
//! ```
//! "overall" pools the three channels. The normalisation by the mean rather than per pixel keeps dark,
//! noisy reference pixels from dominating. Two renders of the same method with different seeds measure
//! the noise floor: their relative RMSE is √2 × each one's own noise.

use glam::Vec3;

use crate::linear_image::{Image, write_rgb8_png};

/// Coverage from which a pixel counts as hair.
pub const MASK_THRESHOLD: f32 = 0.5;

/// Errors per channel (r, g, b) and pooled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    /// Number of mask pixels.
    pub pixels: usize,
    /// Relative RMSE per channel.
    pub rel_rmse: Vec3,
    /// Relative RMSE over all channels.
    pub rel_rmse_overall: f32,
    /// Mean relative (absolute) error per channel.
    pub mean_rel: Vec3,
    /// Mean relative error over all channels.
    pub mean_rel_overall: f32,
    /// Signed bias per channel.
    pub bias: Vec3,
    /// Signed bias over all channels.
    pub bias_overall: f32,
}

/// A and B differ in size, or the mask is empty.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MetricsError {
    /// Sizes differ.
    #[error("image sizes differ: {0}×{1} vs {2}×{3} (mask {4} pixels)")]
    Size(u32, u32, u32, u32, usize),
    /// No pixel reaches the mask threshold.
    #[error("the mask has no hair pixel (coverage ≥ {MASK_THRESHOLD})")]
    EmptyMask,
}

/// The two images and the coverage mask must have the same size.
fn check_sizes(a: &Image, b: &Image, coverage: &[f32]) -> Result<(), MetricsError> {
    if (a.width, a.height) != (b.width, b.height) || coverage.len() != b.pixels.len() {
        return Err(MetricsError::Size(a.width, a.height, b.width, b.height, coverage.len()));
    }
    Ok(())
}

/// Compares `test` with `reference` over the pixels whose `coverage` ≥ [`MASK_THRESHOLD`].
pub fn compare(test: &Image, reference: &Image, coverage: &[f32]) -> Result<Metrics, MetricsError> {
    let (a, b) = (test, reference);
    check_sizes(a, b, coverage)?;
    let (mut n, mut sq, mut abs, mut diff, mut sum) = (0usize, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO);
    for ((pa, pb), _) in a
        .pixels
        .iter()
        .zip(&b.pixels)
        .zip(coverage)
        .filter(|(_, c)| **c >= MASK_THRESHOLD)
    {
        let d = *pa - *pb;
        (n, sq, abs, diff, sum) = (n + 1, sq + d * d, abs + d.abs(), diff + d, sum + *pb);
    }
    if n == 0 {
        return Err(MetricsError::EmptyMask);
    }
    let mean = sum / n as f32;
    let pooled = |v: Vec3| v.element_sum() / sum.element_sum();
    Ok(Metrics {
        pixels: n,
        rel_rmse: (sq / n as f32).powf(0.5) / mean,
        rel_rmse_overall: (sq.element_sum() / (3 * n) as f32).sqrt() / (mean.element_sum() / 3.0),
        mean_rel: abs / sum,
        mean_rel_overall: pooled(abs),
        bias: diff / sum,
        bias_overall: pooled(diff),
    })
}

/// Side of the blocks of [`block_rel_rmse`], pixels.
pub const BLOCK: u32 = 8;

/// Relative RMSE over `block`×`block` blocks: per block, the sums of a and b over its hair pixels (channels
/// pooled); over the blocks where at least a quarter of the pixels are hair, √(mean (A − B)²) / mean B. Far
/// less noisy than per-pixel error where fibres are sub-pixel, so it measures what a model gets wrong.
pub fn block_rel_rmse(test: &Image, reference: &Image, coverage: &[f32], block: u32) -> Result<f32, MetricsError> {
    let (a, b) = (test, reference);
    check_sizes(a, b, coverage)?;
    let (bw, bh) = (b.width.div_ceil(block), b.height.div_ceil(block));
    let mut blocks = vec![(0u32, 0.0f64, 0.0f64); (bw * bh) as usize];
    for (i, ((pa, pb), c)) in a.pixels.iter().zip(&b.pixels).zip(coverage).enumerate() {
        if *c >= MASK_THRESHOLD {
            let (x, y) = (i as u32 % b.width, i as u32 / b.width);
            let k = &mut blocks[((y / block) * bw + x / block) as usize];
            (k.0, k.1, k.2) = (k.0 + 1, k.1 + pa.element_sum() as f64, k.2 + pb.element_sum() as f64);
        }
    }
    let used: Vec<_> = blocks.iter().filter(|k| 4 * k.0 >= block * block).collect();
    if used.is_empty() {
        return Err(MetricsError::EmptyMask);
    }
    let n = used.len() as f64;
    let mse = used.iter().map(|k| (k.1 - k.2).powi(2)).sum::<f64>() / n;
    Ok((mse.sqrt() / (used.iter().map(|k| k.2).sum::<f64>() / n)) as f32)
}

/// Luminance weights (Rec. 709).
fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// False-colour difference: (lum a − lum b) / mean lum b on hair pixels, blue (−`range`) through white (0) to
/// red (+`range`); non-hair pixels dark grey. RGB8, row-major.
pub fn difference_image(test: &Image, reference: &Image, coverage: &[f32], range: f32) -> Vec<u8> {
    let hair = |i: usize| coverage[i] >= MASK_THRESHOLD;
    let (sum, n) = (0..coverage.len())
        .filter(|&i| hair(i))
        .fold((0.0, 0), |(s, n), i| (s + luminance(reference.pixels[i]), n + 1));
    let mean = if n > 0 { sum / n as f32 } else { 1.0 };
    (0..coverage.len())
        .flat_map(|i| {
            if !hair(i) {
                return [40, 40, 40];
            }
            let d = ((luminance(test.pixels[i]) - luminance(reference.pixels[i])) / (mean * range)).clamp(-1.0, 1.0);
            let fade = ((1.0 - d.abs()) * 255.0 + 0.5) as u8;
            if d >= 0.0 { [255, fade, fade] } else { [fade, fade, 255] }
        })
        .collect()
}

/// Writes [`difference_image`] as a PNG.
pub fn write_difference_png(
    path: &std::path::Path,
    test: &Image,
    reference: &Image,
    coverage: &[f32],
    range: f32,
) -> Result<(), crate::linear_image::ImageError> {
    write_rgb8_png(
        path,
        reference.width,
        reference.height,
        &difference_image(test, reference, coverage, range),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_known_errors() {
        let mut b = Image::new(2, 2);
        b.pixels.fill(Vec3::ONE);
        let mut a = b.clone();
        a.pixels[0] = Vec3::splat(1.2);
        a.pixels[1] = Vec3::splat(0.8);
        a.pixels[3] = Vec3::splat(9.0); // outside the mask
        let mask = [1.0, 1.0, 0.6, 0.0];
        let m = compare(&a, &b, &mask).unwrap();
        assert_eq!(m.pixels, 3);
        let rmse = (0.08f32 / 3.0).sqrt();
        assert!((m.rel_rmse_overall - rmse).abs() < 1e-5 && (m.rel_rmse.x - rmse).abs() < 1e-5);
        assert!((m.mean_rel_overall - 0.4 / 3.0).abs() < 1e-5 && m.bias_overall.abs() < 1e-6);
        assert_eq!(compare(&b, &b, &mask).unwrap().rel_rmse_overall, 0.0);
        assert_eq!(compare(&a, &b, &[0.0; 4]), Err(MetricsError::EmptyMask));
        assert!(matches!(
            compare(&a, &Image::new(1, 1), &[1.0]),
            Err(MetricsError::Size(..))
        ));
        // One 2×2 block (block = 2): sums 3.0 + 9 outside the mask, vs 3.0 over the three hair pixels.
        assert!(block_rel_rmse(&a, &b, &mask, 2).unwrap().abs() < 1e-6);
        let mut c = b.clone();
        c.pixels[0] = Vec3::splat(1.6);
        assert!((block_rel_rmse(&c, &b, &mask, 2).unwrap() - 0.2).abs() < 1e-5);
        assert_eq!(block_rel_rmse(&a, &b, &[0.0; 4], 2), Err(MetricsError::EmptyMask));
        let img = difference_image(&a, &b, &mask, 0.5);
        assert_eq!(
            (&img[0..3], &img[3..6], &img[9..12]),
            (&[255, 153, 153][..], &[153, 153, 255][..], &[40, 40, 40][..])
        );
    }
}
