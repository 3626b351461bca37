//! `hair-lookdev plan --scene S [--tolerance 0.05]`: the cheapest real-time configuration of a scene whose
//! image stays within the tolerance of the full model's. Every estimate is measured, not a rule: each candidate
//! is rendered by offline dual through the deep opacity maps' CPU twin (`dual-maps`, the real-time renderer's
//! shading and shadows) at a small size with one seed, and set against the full model rendered the same way;
//! the error is the 8×8-block relative RMSE of the two over hair pixels (it holds the mean bias too).
//!
//! The choices are taken greedily, each on top of those taken before and measured against the full model:
//! first the model on the scene as it is (global forward scattering, local backscatter), then how finely it
//! is sampled: deep-opacity layers (the look-up), map resolution (the rebuild), table θ samples (the bake) and
//! strand level of detail (every k-th strand, widened k× to keep the hair's coverage: fewer ribbons to draw
//! and to walk into the maps). The level of detail goes last because it changes the scene: on fewer, wider
//! strands light crosses fewer fibres, so a term that a dense groom does not need can matter there (a black
//! test groom at 8× needed global forward scattering that its full version did not). A_b over all orders
//! costs nothing at run time and is kept.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::reference::ReferenceCliError;
use super::suite::scene_at_width;
use crate::dual::Terms;
use crate::fiber::FiberParams;
use crate::reference::bvh::SegmentBvh;
use crate::reference::metrics::block_rel_rmse;
use crate::reference::offline_dual::OfflineDual;
use crate::reference::{ReferenceScene, Rendered, render};
use crate::render::deep_opacity::DeepOpacitySettings;
use crate::render::headless::RenderRequest;
use crate::render::session::Session;
use crate::scene::Scene;
use crate::strands::Strands;

/// Arguments of `plan`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct PlanArgs {
    /// Scenes to plan (`*.scene.ron`).
    #[arg(long, num_args = 1.., required = true)]
    pub scene: Vec<PathBuf>,
    /// Largest accepted error against the full model (8×8-block relative RMSE, 0.05 = 5 %).
    #[arg(long, default_value_t = 0.05)]
    pub tolerance: f32,
    /// Width of the image the plan is for, and of its estimating renders (height keeps the aspect): the
    /// tolerance holds at this pixel scale (a level of detail's error grows as pixels shrink).
    #[arg(long, default_value_t = 64)]
    pub width: u32,
    /// Samples per pixel of the estimating renders to start from (one seed for all, so their noise mostly
    /// cancels); doubled until their own noise is at most half the tolerance.
    #[arg(long, default_value_t = 64)]
    pub spp: u32,
    /// Also render the full and the planned configuration with the real-time renderer (converged, at
    /// `--verify-width`) and print their difference and cost as a Markdown table.
    #[arg(long)]
    pub verify: bool,
    /// Width of the verifying real-time renders (default: `--width`, the image the plan is for).
    #[arg(long)]
    pub verify_width: Option<u32>,
    /// Accumulated samples of the verifying real-time renders (at 16 the check's own noise, two images of
    /// different strands, put six level-of-detail plans over a 5 % tolerance that 64 samples put under it).
    #[arg(long, default_value_t = 64)]
    pub verify_samples: u32,
}

/// A real-time configuration: what the plan chooses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quality {
    /// Shading terms.
    pub terms: Terms,
    /// Deep-opacity layers.
    pub layers: u32,
    /// Deep-opacity map resolution, texels a side.
    pub resolution: u32,
    /// Table samples over θ.
    pub theta_samples: usize,
    /// Strand level of detail: every k-th strand, widened k× (1: every strand).
    pub strand_step: usize,
}

impl Quality {
    /// The full model: every term, A_b over all orders, 8 layers, 512² maps, a table of `theta_samples` over θ
    /// (the scene's), every strand.
    pub fn full(theta_samples: usize) -> Self {
        Self {
            terms: crate::render::luts::REALTIME_TERMS,
            layers: DeepOpacitySettings::default().layers,
            resolution: DeepOpacitySettings::default().resolution,
            theta_samples,
            strand_step: 1,
        }
    }
}

impl Quality {
    /// A real-time request for the scene `desc` (its strands and fibre loaded) at this quality.
    pub fn request(&self, desc: &Scene, strands: &Strands, fiber: FiberParams) -> RenderRequest {
        let mut r = RenderRequest::new(desc, strands.level_of_detail(self.strand_step), fiber);
        r.look.terms = self.terms;
        r.look.dims.theta = self.theta_samples;
        r.deep_opacity.layers = self.layers;
        r.deep_opacity.resolution = self.resolution;
        r
    }
}

/// One decision of the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// What was decided, e.g. "global forward scattering: off".
    pub decision: String,
    /// Why, with the measured estimate.
    pub reason: String,
}

/// The plan: the chosen configuration, its estimated error against the full model and each decision.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The configuration.
    pub quality: Quality,
    /// Its estimated error against the full model.
    pub error: f32,
    /// The estimates' own noise: the full model against itself with another seed.
    pub noise: f32,
    /// Samples per pixel the estimates took.
    pub spp: u32,
    /// The decisions, in the order taken.
    pub choices: Vec<Choice>,
}

/// Most samples per pixel the estimator raises itself to.
const MAX_SPP: u32 = 1024;

/// Renders a view at a [`Quality`] through the maps' CPU twin, one seed, and measures it against the full
/// model's render; counts its renders for the progress report.
struct Estimator<'a> {
    base: &'a ReferenceScene,
    spp: u32,
    full: Rendered,
    /// The full model against itself rendered with another seed: the estimates' own noise.
    noise: f32,
    go_on: &'a mut dyn FnMut(usize) -> bool,
    renders: usize,
}

impl<'a> Estimator<'a> {
    /// The estimator at `spp` samples, doubled (up to [`MAX_SPP`]) until the estimates' own noise is at most
    /// half the tolerance, so that a change the tolerance would reject is not lost in noise. `None` once
    /// `go_on` (told the renders so far) says stop.
    fn new(
        base: &'a ReferenceScene,
        spp: u32,
        tolerance: f32,
        go_on: &'a mut dyn FnMut(usize) -> bool,
    ) -> Option<Self> {
        let full_quality = Quality::full(base.settings.theta_samples);
        if !go_on(0) {
            return None;
        }
        let mut e = Self {
            base,
            spp: spp.max(1),
            full: render_at(base, &full_quality, spp.max(1), 1),
            noise: 0.0,
            go_on,
            renders: 1,
        };
        loop {
            e.noise = e.error(&full_quality, 2)?;
            // Not finite: no hair pixel to measure (or a broken render), which more samples do not change.
            if e.noise <= 0.5 * tolerance || e.spp >= MAX_SPP || !e.noise.is_finite() {
                return Some(e);
            }
            if !(e.go_on)(e.renders) {
                return None;
            }
            e.spp *= 2;
            e.full = render_at(base, &full_quality, e.spp, 1);
            e.renders += 1;
        }
    }

    /// The error of `q` (rendered with `seed`) against the full model's render; `None` when told to stop.
    fn error(&mut self, q: &Quality, seed: u64) -> Option<f32> {
        if !(self.go_on)(self.renders) {
            return None;
        }
        let test = render_at(self.base, q, self.spp, seed);
        self.renders += 1;
        Some(block_rel_rmse(&test.image, &self.full.image, &self.full.coverage, 8).unwrap_or(f32::INFINITY))
    }

    /// The estimated error of `q` against the full model. With another strand set (a level of detail) every
    /// path differs, so the render is as independent of the full one's noise as another seed's would be: that
    /// seed's error ([`Self::noise`]) is taken out in quadrature. Otherwise both share the seed and the camera
    /// rays, and their noise mostly cancels.
    fn estimate(&mut self, q: &Quality) -> Option<f32> {
        let e = match self.error(q, 1)? {
            e if e.is_finite() => e,
            _ => return Some(f32::INFINITY), // a non-finite pixel rejects the candidate
        };
        Some(match q.strand_step {
            1 => e,
            _ => (e * e - self.noise * self.noise).max(0.0).sqrt(),
        })
    }
}

/// Offline dual through the maps' CPU twin at quality `q` (the view's fibres replaced by the level of detail).
fn render_at(base: &ReferenceScene, q: &Quality, spp: u32, seed: u64) -> Rendered {
    let mut scene = base.clone();
    if q.strand_step > 1 {
        let strands = base.strands.level_of_detail(q.strand_step);
        scene.bvh = Arc::new(SegmentBvh::new(&strands));
        scene.strands = Arc::new(strands);
    }
    scene.settings.theta_samples = q.theta_samples;
    let maps = DeepOpacitySettings {
        layers: q.layers,
        resolution: q.resolution,
        ..DeepOpacitySettings::default()
    };
    let dual = OfflineDual::new(&scene, q.terms).deep_opacity_maps(&scene, &maps);
    render(&scene, &dual, spp, seed, 1, |_| {})
}

/// "2nd", "3rd", "4th", "21st", …
pub fn ordinal(k: usize) -> String {
    let suffix = match (k % 10, k % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{k}{suffix}")
}

/// One candidate change: its name and its options for a configuration, the cheapest first.
type Candidate = (&'static str, fn(&Quality) -> Vec<(String, Quality)>);

/// The candidates in the order they are decided: the model's terms on the scene as it is, then how finely the
/// maps, the tables and the strands sample it; each lists its options, the cheapest first.
fn candidates() -> Vec<Candidate> {
    vec![
        ("global forward scattering", |q| {
            let off = Terms {
                global_forward: false,
                ..q.terms
            };
            let mut options = vec![("off".into(), Quality { terms: off, ..*q })];
            if q.terms.along_cone() {
                let straight = Terms {
                    cone_forward: false,
                    ..q.terms
                };
                options.push(("the straight ray".into(), Quality { terms: straight, ..*q }));
            }
            options
        }),
        ("local backscatter", |q| {
            let terms = Terms {
                local_backscatter: false,
                ..q.terms
            };
            vec![("off".into(), Quality { terms, ..*q })]
        }),
        ("deep-opacity layers", |q| {
            [1, 2, 4]
                .into_iter()
                .filter(|&l| l < q.layers)
                .map(|l| (format!("{l}"), Quality { layers: l, ..*q }))
                .collect()
        }),
        ("deep-opacity maps", |q| {
            vec![("256²".into(), Quality { resolution: 256, ..*q })]
        }),
        ("table θ samples", |q| {
            [16, 32]
                .into_iter()
                .filter(|&t| t < q.theta_samples)
                .map(|t| (format!("{t}"), Quality { theta_samples: t, ..*q }))
                .collect()
        }),
        ("strand level of detail", |q| {
            [8, 4, 2]
                .into_iter()
                .map(|k| {
                    (
                        format!("every {} strand, {k}× wide", ordinal(k)),
                        Quality { strand_step: k, ..*q },
                    )
                })
                .collect()
        }),
    ]
}

/// Estimating renders a plan starting at `spp` takes at most: the full model and its noise render at each
/// sample count up to [`MAX_SPP`], then every option of every candidate.
pub fn most_renders(spp: u32) -> usize {
    let counts = std::iter::successors(Some(spp.max(1)), |s| (*s < MAX_SPP).then_some(2 * s)).count();
    2 * counts
        + candidates()
            .iter()
            .map(|(_, options)| options(&Quality::full(64)).len())
            .sum::<usize>()
}

/// Plans the scene at `path` at `width` ([`plan_view`]).
pub fn plan(path: &Path, tolerance: f32, width: u32, spp: u32) -> Result<Plan, ReferenceCliError> {
    let desc = scene_at_width(path, Some(width))?;
    let base =
        ReferenceScene::new(&desc, &desc.strands(path)?, desc.fiber_params(path)?).with_head(desc.head_shape(path)?);
    Ok(plan_view(&base, tolerance, spp, &mut |_| true).expect("never cancelled"))
}

/// Plans a view (its camera at the estimating renders' size): each candidate's cheapest option whose error
/// against the full model (with the choices before it), plus the estimates' own noise, is within `tolerance` is
/// taken; otherwise the full setting is kept, with the error that dropping it would cost as the reason. Before
/// each render `go_on` is told how many were done; `None` when it said stop.
pub fn plan_view(
    base: &ReferenceScene,
    tolerance: f32,
    spp: u32,
    go_on: &mut dyn FnMut(usize) -> bool,
) -> Option<Plan> {
    let mut estimator = Estimator::new(base, spp, tolerance, go_on)?;
    let noise = estimator.noise;
    let mut quality = Quality::full(base.settings.theta_samples);
    if !noise.is_finite() {
        return Some(Plan {
            quality,
            error: 0.0,
            noise,
            spp: estimator.spp,
            choices: vec![Choice {
                decision: "everything kept".into(),
                reason: "no hair in the estimating view (or a non-finite render), so nothing to measure a change by"
                    .into(),
            }],
        });
    }
    let mut error = 0.0;
    let mut choices = Vec::new();
    for (name, options) in candidates() {
        let mut best: Option<f32> = None;
        let mut taken = None;
        for (label, q) in options(&quality) {
            // Never below the estimate before: a change adds its error to the earlier ones', and a drop
            // below them is the estimates' noise.
            let e = estimator.estimate(&q)?.max(error);
            best = Some(best.map_or(e, |b| b.min(e)));
            // Taken only when the estimate plus its own noise is within the tolerance.
            if e + noise <= tolerance {
                taken = Some((label, q, e));
                break;
            }
        }
        // "e %<what>, e + noise % with the estimates' noise (<cmp> tolerance %)".
        let measured = |e: f32, what: &str, cmp: &str| {
            format!(
                "{:.1} %{what}, {:.1} % with the estimates' noise ({cmp} {:.1} %)",
                100.0 * e,
                100.0 * (e + noise),
                100.0 * tolerance
            )
        };
        let choice = match (taken, best) {
            (Some((label, q, e)), _) => {
                (quality, error) = (q, e);
                Choice {
                    decision: format!("{name}: {label}"),
                    reason: measured(e, " from the full model", "≤"),
                }
            }
            (None, Some(e)) => Choice {
                decision: format!("{name}: kept"),
                reason: format!("dropping it costs at least {}", measured(e, "", ">")),
            },
            (None, None) => Choice {
                decision: format!("{name}: kept"),
                reason: "already at its cheapest".into(),
            },
        };
        choices.push(choice);
    }
    choices.push(Choice {
        decision: format!(
            "A_b and T_f over all orders: {}",
            if quality.terms.all_orders { "on" } else { "off" }
        ),
        reason: "costs nothing at run time (table content only)".into(),
    });
    Some(Plan {
        quality,
        error,
        noise,
        spp: estimator.spp,
        choices,
    })
}

/// Runs `plan`, printing each decision and the configuration.
pub fn run(args: &PlanArgs) -> Result<(), ReferenceCliError> {
    run_to(args, &mut std::io::stdout().lock()).map(|_| ())
}

/// The real-time renderer's check of a plan: the planned image against the full model's and both costs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Verified {
    /// 8×8-block relative RMSE of the planned image against the full model's, over hair pixels.
    pub error: f32,
    /// Seconds from a light move to the converged image, full model.
    pub full_seconds: f64,
    /// The same, planned configuration.
    pub planned_seconds: f64,
    /// Pixels of either image that are not finite (must be 0).
    pub non_finite: usize,
}

/// Renders the scene at `path` with the full model and with `planned` on the real-time renderer, converged
/// over `samples` at `width`, each timed from a light move (maps rebuilt) to its converged image.
pub fn verify(path: &Path, planned: &Quality, width: u32, samples: u32) -> Result<Verified, ReferenceCliError> {
    let desc = scene_at_width(path, Some(width))?;
    let (strands, fiber, head) = (desc.strands(path)?, desc.fiber_params(path)?, desc.head_shape(path)?);
    let failed = |source| ReferenceCliError::Realtime {
        path: path.to_owned(),
        source: Box::new(source),
    };
    let converged = |q: &Quality| {
        let mut request = q.request(&desc, &strands, fiber.clone());
        (request.samples, request.head) = (samples, head.clone());
        let mut session = Session::new(request).map_err(failed)?;
        session.rebuild_maps();
        session.converge().map_err(failed)
    };
    let (full, plan) = (
        converged(&Quality::full(desc.render.theta_samples))?,
        converged(planned)?,
    );
    let coverage: Vec<f32> = full.capture.pixels.iter().map(|p| p[3]).collect();
    let error = block_rel_rmse(&plan.capture.to_image(), &full.capture.to_image(), &coverage, 8).map_err(|source| {
        ReferenceCliError::Metrics {
            path: path.to_owned(),
            source,
        }
    })?;
    let non_finite = [&full, &plan]
        .iter()
        .flat_map(|c| &c.capture.pixels)
        .filter(|p| !p.iter().all(|v| v.is_finite()))
        .count();
    Ok(Verified {
        error,
        full_seconds: full.seconds,
        planned_seconds: plan.seconds,
        non_finite,
    })
}

/// Runs `plan` on every scene, printing each decision and configuration to `out` (and with `--verify` the
/// table of each plan against the full model on the real-time renderer); returns the plans.
pub fn run_to(args: &PlanArgs, out: &mut dyn Write) -> Result<Vec<Plan>, ReferenceCliError> {
    let mut print = |line: String| writeln!(out, "{line}").map_err(ReferenceCliError::Stdout);
    let mut plans = Vec::new();
    let mut table = vec![
        "| scene | plan | estimated | real-time vs full | full | planned | cost ratio | non-finite pixels |".to_owned(),
        "|---|---|---|---|---|---|---|---|".to_owned(),
    ];
    for path in &args.scene {
        let p = plan(path, args.tolerance, args.width, args.spp)?;
        print(format!("{}:", path.display()))?;
        for c in &p.choices {
            print(format!("  {} ({})", c.decision, c.reason))?;
        }
        print(format!(
            "  estimated error against the full model: {:.1} % (the estimates' own noise: {:.1} % at {} spp)",
            100.0 * p.error,
            100.0 * p.noise,
            p.spp
        ))?;
        if args.verify {
            let width = args.verify_width.unwrap_or(args.width);
            let v = verify(path, &p.quality, width, args.verify_samples)?;
            let dropped: Vec<&str> = p
                .choices
                .iter()
                .filter(|c| !c.decision.ends_with("kept") && !c.decision.starts_with("A_b"))
                .map(|c| c.decision.as_str())
                .collect();
            table.push(format!(
                "| {} | {} | {:.1} % | {:.1} % | {:.2} s | {:.2} s | {:.2} | {} |",
                super::suite::stem(path),
                if dropped.is_empty() {
                    "full".to_owned()
                } else {
                    dropped.join("; ")
                },
                100.0 * p.error,
                100.0 * v.error,
                v.full_seconds,
                v.planned_seconds,
                v.planned_seconds / v.full_seconds,
                v.non_finite
            ));
        }
        plans.push(p);
    }
    if args.verify {
        print(table.join("\n"))?;
    }
    Ok(plans)
}
