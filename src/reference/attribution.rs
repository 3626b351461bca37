//! Error attribution: each camera ray's radiance split the way the dual model splits light, so that every
//! dual-scattering term can be set against the path-traced quantity it models.
//!
//! For a path tracer sample, number the fibre hits from the camera x_1, x_2, …; next-event estimation at
//! x_d towards light j adds a contribution that went light → x_d → … → x_1 → camera: d fibre events. It is
//! filed under one of four terms by two facts about x_1, the point the dual model shades:
//! ```text
//! direct            d = 1                       (x_1 lit: a shadow ray from it reaches light j)
//! lit_multiple      d ≥ 2, x_1 lit              ↔ dual's (1 − s) d_b f_back^dir
//! shadowed_forward  d ≥ 2, x_1 shadowed, ω_1·ω_j > 0   ↔ s T_f f_s^sc
//! shadowed_back     d ≥ 2, x_1 shadowed, ω_1·ω_j ≤ 0   ↔ s T_f d_b f_back^sc
//! ```
//! with ω_1 the direction from x_1 to x_2 (where the light last came from) and ω_j the direction from x_1 to
//! the light. The dual model says a shadowed point receives light that crossed the fibres towards the light
//! (it arrives from the light's side, read by the fibre: f_s^sc) plus light that went past and was sent back by
//! the fibres behind (it arrives from the far side: f_back^sc); a lit point receives the light itself (d = 1)
//! plus what its neighbourhood sends back (f_back^dir). The split by the light's side is a choice that every
//! path can make; light arriving sideways at a lit point is counted as `lit_multiple`, where the model has
//! only backscatter for it. The same contribution is also filed by its event count d (1, 2, 3, ≥ 4), and the
//! part of `lit_multiple` with ω_1·ω_j > 0 (arriving from the light's side, which dual's f_back does not send:
//! forward scattering by lit neighbours) is kept apart as `lit_multiple_light_side`.
//! Offline dual fills the four terms from [`crate::dual::ShadeTerms`]; it has no event counts.
//! Background light (camera rays that miss, or environment light on the hair) is in no term.

use std::path::Path;

use glam::Vec3;

use crate::linear_image::{Image, ImageError};

/// Names of the four terms, in [`Split::terms`] order (also the AOV file stems).
pub const TERM_NAMES: [&str; 4] = ["direct", "lit_multiple", "shadowed_forward", "shadowed_back"];
/// Names of the event-count bins, in [`Split::events`] order.
pub const EVENT_NAMES: [&str; 4] = ["events_1", "events_2", "events_3", "events_4plus"];

/// Channels of a split: the four terms, the four event bins, the light-side part of `lit_multiple`.
pub const CHANNELS: usize = 9;

/// The name of channel `k`: the terms (0..4), the event bins (4..8), then `lit_multiple_light_side` (8).
pub fn channel_name(k: usize) -> &'static str {
    match k {
        0..4 => TERM_NAMES[k],
        4..8 => EVENT_NAMES[k - 4],
        _ => "lit_multiple_light_side",
    }
}

/// One estimate's radiance by term and by event count, RGB, W/(m²·sr).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Split {
    /// direct, lit_multiple, shadowed_forward, shadowed_back (see the module doc).
    pub terms: [Vec3; 4],
    /// 1, 2, 3 and ≥ 4 fibre events (path tracer only).
    pub events: [Vec3; 4],
    /// The part of `lit_multiple` arriving at x_1 from the light's side (path tracer only).
    pub lit_light_side: Vec3,
}

impl Split {
    /// Adds a path-traced contribution of `events` fibre events to `term`; `from_light_side` as for
    /// [`Split::path_term`].
    pub fn add_path(&mut self, term: usize, events: u32, from_light_side: bool, c: Vec3) {
        self.terms[term] += c;
        self.events[(events.max(1) as usize - 1).min(3)] += c;
        if term == 1 && from_light_side {
            self.lit_light_side += c;
        }
    }

    /// The term a path tracer contribution belongs to (module doc): `depth` the 0-based index of the hit
    /// that connected to the light, `first_lit` whether x_1 sees it, `from_light_side` whether ω_1·ω_j > 0.
    pub fn path_term(depth: u32, first_lit: bool, from_light_side: bool) -> usize {
        match (depth, first_lit, from_light_side) {
            (0, _, _) => 0,
            (_, true, _) => 1,
            (_, false, true) => 2,
            (_, false, false) => 3,
        }
    }

    /// Channel `k` ([`channel_name`]).
    pub fn channel(&self, k: usize) -> Vec3 {
        match k {
            0..4 => self.terms[k],
            4..8 => self.events[k - 4],
            _ => self.lit_light_side,
        }
    }

    /// Sets channel `k` ([`channel_name`]).
    pub fn set_channel(&mut self, k: usize, v: Vec3) {
        match k {
            0..4 => self.terms[k] = v,
            4..8 => self.events[k - 4] = v,
            _ => self.lit_light_side = v,
        }
    }

    /// Adds `k` times another split, term by term and bin by bin.
    pub fn add_scaled(&mut self, o: &Split, k: f32) {
        for i in 0..4 {
            self.terms[i] += o.terms[i] * k;
            self.events[i] += o.events[i] * k;
        }
        self.lit_light_side += o.lit_light_side * k;
    }
}

/// Per-pixel mean splits of a render (the AOVs).
#[derive(Clone, Debug, PartialEq)]
pub struct Aovs {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Row-major mean split per pixel.
    pub pixels: Vec<Split>,
}

impl Aovs {
    /// All-zero AOVs.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![Split::default(); (width * height) as usize],
        }
    }

    /// Sets pixel `i` to the mean of `sum` over `samples`.
    pub fn set_mean(&mut self, i: usize, sum: &Split, samples: u32) {
        let mut m = Split::default();
        m.add_scaled(sum, 1.0 / samples.max(1) as f32);
        self.pixels[i] = m;
    }

    /// One channel as an image ([`channel_name`]).
    pub fn channel(&self, k: usize) -> Image {
        let pixels = self.pixels.iter().map(|s| s.channel(k)).collect();
        Image {
            width: self.width,
            height: self.height,
            pixels,
        }
    }

    /// Sum of each channel over the pixels where `mask` holds ([`channel_name`] order).
    pub fn sums(&self, mask: impl Fn(usize) -> bool) -> [Vec3; CHANNELS] {
        let mut out = [Vec3::ZERO; CHANNELS];
        for (_, s) in self.pixels.iter().enumerate().filter(|(i, _)| mask(*i)) {
            for (k, o) in out.iter_mut().enumerate() {
                *o += s.channel(k);
            }
        }
        out
    }

    /// Writes `dir/<name>.exr` for every term, and for the event bins and the light-side part when `events`
    /// (path tracer).
    pub fn write(&self, dir: &Path, events: bool) -> Result<(), ImageError> {
        std::fs::create_dir_all(dir).map_err(|source| ImageError::Io {
            path: dir.into(),
            source,
        })?;
        for k in 0..if events { CHANNELS } else { 4 } {
            self.channel(k).write(&dir.join(format!("{}.exr", channel_name(k))))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contributions_are_filed_by_first_vertex_and_events() {
        assert_eq!(Split::path_term(0, true, false), 0);
        assert_eq!(Split::path_term(3, true, false), 1);
        assert_eq!(Split::path_term(1, false, true), 2);
        assert_eq!(Split::path_term(1, false, false), 3);
        let mut s = Split::default();
        s.add_path(2, 2, true, Vec3::X);
        s.add_path(3, 9, false, Vec3::Y);
        assert_eq!(s.terms[2] + s.terms[3], Vec3::new(1.0, 1.0, 0.0));
        assert_eq!((s.events[1], s.events[3]), (Vec3::X, Vec3::Y));
        assert_eq!(s.lit_light_side, Vec3::ZERO, "only lit_multiple has a light-side part");
        s.add_path(1, 2, true, Vec3::Z);
        s.add_path(1, 3, false, Vec3::Z);
        assert_eq!((s.terms[1], s.lit_light_side), (2.0 * Vec3::Z, Vec3::Z));
        s.add_path(1, 3, false, -Vec3::Z);
        s.add_path(1, 2, true, -Vec3::Z);
        let mut a = Aovs::new(2, 1);
        a.set_mean(1, &s, 4);
        assert_eq!(a.channel(3).pixels[1], Vec3::new(0.0, 0.25, 0.0));
        assert_eq!(a.sums(|i| i == 1)[7], Vec3::new(0.0, 0.25, 0.0));
        assert_eq!(a.sums(|i| i == 0)[7], Vec3::ZERO);
    }
}
