//! This view's speed-against-error chart, in the panel: every real-time configuration shown since the Reference
//! view started on this view is a point at (seconds from its change to its converged image, as the window
//! measured it, so with vsync on at least samples/refresh rate; its 8×8-block relative RMSE against the reference), all against the latest reference pass, so the
//! points stay comparable as the reference converges. The CPU methods (single scattering and offline dual, at
//! [`CPU_SPP`] samples per pixel) render the same view in the background once the reference has its first pass,
//! and are points too (seconds from their start, table bake included, to their image). The current
//! configuration is marked and the Pareto front drawn (the points no other beats on both). A new view (the
//! reference restarts) cancels them and starts a new chart.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use bevy::prelude::*;
use bevy_egui::egui;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};

use super::reference_view::{ReferenceSource, ReferenceView, spare_threads};
use crate::dual::Terms;
use crate::linear_image::Image as LinearImage;
use crate::reference::background::spawn_pooled;
use crate::reference::chart::{ChartPoint, pareto_front};
use crate::reference::metrics::{BLOCK, block_rel_rmse};
use crate::reference::offline_dual::OfflineDual;
use crate::reference::{ReferenceScene, render_while};
use crate::render::deep_opacity::DeepOpacitySettings;
use crate::render::hair::StrandDetail;
use crate::render::luts::HairLook;
use crate::render::progressive::Progressive;

/// One configuration's converged real-time image of this view and what it cost.
#[derive(Clone, Debug)]
pub struct Measured {
    /// The configuration, e.g. "dual · 8 layers · 512² · every strand".
    pub label: String,
    /// Seconds from its change to its converged image, as the window measured it (vsync included).
    pub seconds: f64,
    /// Its converged image at the reference's size.
    pub image: LinearImage,
}

/// Samples per pixel of the CPU methods' renders of the view.
pub const CPU_SPP: u32 = 16;

/// The CPU methods rendering one view in the background, one after the other.
struct CpuRenders {
    cancel: Arc<AtomicBool>,
    done: Arc<Mutex<Vec<Measured>>>,
}

impl CpuRenders {
    /// Renders single scattering, then offline dual, of the scene `scene` makes, on all cores but one; each lands
    /// in `done` as it finishes. Stops between passes once cancelled.
    fn start(scene: impl FnOnce() -> ReferenceScene + Send + 'static) -> Self {
        let (cancel, done) = (Arc::new(AtomicBool::new(false)), Arc::new(Mutex::new(Vec::new())));
        let job = (cancel.clone(), done.clone());
        spawn_pooled(spare_threads(), move || {
            let (cancel, done) = job;
            let scene = scene();
            for (name, terms) in [("single", Terms::SINGLE), ("dual", Terms::DUAL)] {
                let started = Instant::now();
                let method = OfflineDual::new(&scene, terms);
                let r = render_while(&scene, &method, CPU_SPP, 1, CPU_SPP, |_| {
                    !cancel.load(Ordering::Relaxed)
                });
                if r.spp < CPU_SPP {
                    return;
                }
                if let Ok(mut done) = done.lock() {
                    done.push(Measured {
                        label: format!("CPU {name} · {CPU_SPP} spp"),
                        seconds: started.elapsed().as_secs_f64(),
                        image: r.image,
                    });
                }
            }
        });
        Self { cancel, done }
    }
}

impl Drop for CpuRenders {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}

/// The chart of the current view.
#[derive(Resource, Default)]
pub struct ViewChart {
    /// Every configuration measured on this view, one per label (the latest measurement).
    pub measured: Vec<Measured>,
    /// The CPU methods' renders of this view, as they land.
    pub cpu: Vec<Measured>,
    cpu_renders: Option<CpuRenders>,
    /// The configuration shown now.
    pub current: String,
    /// The measured configurations against the latest reference pass ([`ViewChart::points`]), scored once per
    /// new pass or measurement, not every frame the panel draws.
    pub points: Vec<ChartPoint>,
    /// (view generation, reference spp, measurements) the points were scored at.
    scored: (u64, u32, usize),
    generation: u64,
    restarted_at: Option<Instant>,
    /// The configuration that converged last and its time.
    converged: Option<(String, f64)>,
    recorded: bool,
}

impl ViewChart {
    /// The measured configurations against `view`'s latest reference (those whose error cannot be measured left
    /// out).
    pub fn points(&self, view: &ReferenceView) -> Vec<ChartPoint> {
        let Some(r) = &view.reference else {
            return Vec::new();
        };
        self.measured
            .iter()
            .chain(&self.cpu)
            .filter_map(|m| {
                let e = block_rel_rmse(&m.image, &r.image, &r.coverage, BLOCK).ok()?;
                Some(ChartPoint {
                    method: m.label.clone(),
                    spp: r.spp,
                    seconds: m.seconds,
                    rel_rmse: e as f64,
                    bias: 0.0,
                })
            })
            .collect()
    }
}

/// The configuration as the chart names it (`theta`: the table's samples over θ).
pub fn configuration(terms: Terms, theta: usize, settings: &DeepOpacitySettings, detail: StrandDetail) -> String {
    let model = match (terms.local_backscatter, terms.global_forward) {
        (true, true) => "dual",
        (false, true) => "dual without local backscatter",
        (true, false) => "single + local backscatter",
        (false, false) => "single",
    };
    let strands = match detail.step {
        1 => "every strand".to_string(),
        k => format!("every {} strand", crate::cli::plan::ordinal(k)),
    };
    format!(
        "{model}{}{} · {} layers · {}² · θ {theta} · {strands}",
        if terms.all_orders { "" } else { " (A_1+A_3)" },
        if terms.along_cone() || !terms.global_forward {
            ""
        } else {
            " (straight T_f)"
        },
        settings.layers,
        settings.resolution
    )
}

/// Times each configuration from its last restart to convergence and records its image once the Reference view
/// has read it back; clears the chart when the view changes.
pub fn record_configurations(
    mut chart: ResMut<ViewChart>,
    view: Res<ReferenceView>,
    look: Res<HairLook>,
    settings: Res<DeepOpacitySettings>,
    detail: Res<StrandDetail>,
    cameras: Query<&Progressive>,
    source: Option<Res<ReferenceSource>>,
) {
    if chart.generation != view.generation {
        (chart.generation, chart.measured, chart.cpu, chart.cpu_renders) =
            (view.generation, Vec::new(), Vec::new(), None);
    }
    // The CPU methods start once the reference has its first pass (its BVH is built then, and shared).
    if let (None, true, Some(source)) = (&chart.cpu_renders, view.reference.is_some(), source.as_deref()) {
        chart.cpu_renders = view.scene_of_view(source).map(CpuRenders::start);
    }
    let landed: Vec<Measured> = chart
        .cpu_renders
        .as_ref()
        .and_then(|c| c.done.lock().ok().map(|mut d| std::mem::take(&mut *d)))
        .unwrap_or_default();
    chart.cpu.extend(landed);
    chart.current = configuration(look.terms, look.dims.theta, &settings, *detail);
    let Some(p) = cameras.iter().next() else {
        return;
    };
    if p.samples <= 1 && p.adding {
        // The clock runs from the first restart after the last convergence (a change, its bake and rebuild).
        if chart.restarted_at.is_none() {
            chart.restarted_at = Some(Instant::now());
        }
        (chart.converged, chart.recorded) = (None, false);
    } else if p.converged()
        && let Some(t) = chart.restarted_at.take()
    {
        chart.converged = Some((chart.current.clone(), t.elapsed().as_secs_f64()));
    }
    // The image read back after this convergence, under the configuration that converged.
    if let (Some((label, seconds)), Some(image), false) = (chart.converged.clone(), &view.realtime, chart.recorded) {
        chart.measured.retain(|m| m.label != label);
        chart.measured.push(Measured {
            label,
            seconds,
            image: image.clone(),
        });
        chart.recorded = true;
    }
    let now = (
        view.generation,
        view.reference.as_ref().map_or(0, |r| r.spp),
        chart.measured.len() + chart.cpu.len(),
    );
    if chart.scored != now {
        (chart.points, chart.scored) = (chart.points(&view), now);
    }
}

/// The chart in the panel (log axes), once the Reference view has a reference and a configuration is measured.
pub fn show(ui: &mut egui::Ui, chart: &ViewChart) {
    let points = &chart.points;
    if points.is_empty() {
        ui.label("chart: shows each configuration once it has converged against the reference");
        return;
    }
    let front = pareto_front(points);
    let at = |p: &ChartPoint| [p.seconds.max(1e-6).log10(), p.rel_rmse.max(1e-6).log10()];
    Plot::new("view_chart")
        .height(180.0)
        .legend(Legend::default())
        .x_axis_label("log₁₀ seconds to converge")
        .y_axis_label("log₁₀ block RMSE vs reference")
        .show(ui, |plot| {
            let line: PlotPoints = front.iter().map(|&k| at(&points[k])).collect();
            plot.line(Line::new("Pareto front", line).style(egui_plot::LineStyle::dashed_loose()));
            for p in points {
                let current = p.method == chart.current;
                let marker = Points::new(p.method.clone(), vec![at(p)]).radius(if current { 6.0 } else { 3.5 });
                plot.points(if current {
                    marker.shape(egui_plot::MarkerShape::Diamond).filled(true)
                } else {
                    marker
                });
            }
        });
    for p in points {
        let mark = if p.method == chart.current { "▶" } else { " " };
        ui.label(format!(
            "{mark} {}: {:.2} s, {:.1} %",
            p.method,
            p.seconds,
            100.0 * p.rel_rmse
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configurations_are_named_by_what_differs() {
        let s = DeepOpacitySettings::default();
        let full = configuration(Terms::DUAL, 64, &s, StrandDetail::default());
        assert!(full.starts_with("dual ·") && full.contains("every strand"), "{full}");
        let lod = configuration(Terms::SINGLE, 64, &s, StrandDetail { step: 2 });
        assert_ne!(
            full,
            configuration(Terms::DUAL, 16, &s, StrandDetail::default()),
            "θ is part of it"
        );
        assert!(lod.starts_with("single") && lod.contains("every 2nd strand"), "{lod}");
        let ordinals = [1, 2, 3, 4, 11, 12, 21, 22].map(crate::cli::plan::ordinal);
        assert_eq!(ordinals.join(" "), "1st 2nd 3rd 4th 11th 12th 21st 22nd");
        assert_ne!(full, lod);
    }
}
