//! The lookdev panel (egui). Sliders edit a draft of the look; a valid draft that differs from the current
//! look is committed once (so a drag of n steps bakes at most n times, and an idle frame bakes nothing).

pub mod auto_quality;
pub mod reference_view;
pub mod view_chart;

use std::path::PathBuf;

use bevy::camera::Viewport;
use bevy::prelude::*;
use bevy_egui::{EguiContexts, egui};
use glam::Vec3;

use crate::dual::Terms;
use crate::fiber::{Absorption, ChiangLobes, FiberModel, FiberParams, MarschnerLobes};
use crate::presets;
use crate::render::deep_opacity::{DeepOpacityRebuilds, DeepOpacitySettings};
use crate::render::hair::{HairGeometry, StrandDetail};
use crate::render::luts::{HairLook, TableBakes};
use crate::render::progressive::Progressive;
use crate::rig::LightRig;
use auto_quality::AutoQuality;
use reference_view::ReferenceView;

/// What the panel edits before it reaches the look.
#[derive(Resource, Clone, Debug)]
pub struct LookEditor {
    /// The fibre as the sliders show it.
    pub draft: FiberParams,
    /// The last problem to show (a bad preset, a failed save).
    pub message: Option<String>,
    /// Path for "Save as".
    pub save_path: String,
    /// Path for "Load".
    pub load_path: String,
}

impl LookEditor {
    /// An editor showing `fiber`.
    pub fn new(fiber: &FiberParams) -> Self {
        Self {
            draft: fiber.clone(),
            message: None,
            save_path: "my_look.fiber.ron".into(),
            load_path: String::new(),
        }
    }

    /// "Load": reads the preset at `load_path` into the draft; on any error the draft stays as it was and the
    /// message names the file and what is wrong. Returns whether the draft changed.
    pub fn load(&mut self) -> bool {
        let mut draft = self.draft.clone();
        match presets::load_into(&PathBuf::from(&self.load_path), &mut draft) {
            Ok(()) => {
                self.draft = draft;
                self.message = None;
                true
            }
            Err(e) => {
                self.message = Some(e.to_string());
                false
            }
        }
    }

    /// "Save as": writes the draft to `save_path` (atomically; a failure leaves any file there as it was) and
    /// says so, or why not, in the message.
    pub fn save(&mut self) {
        self.message = Some(match presets::save(&PathBuf::from(&self.save_path), &self.draft) {
            Ok(()) => format!("saved {}", self.save_path),
            Err(e) => e.to_string(),
        });
    }

    /// Commits the draft to the look if it is valid and differs; an invalid draft is reported, not applied.
    pub fn commit(&mut self, look: &mut HairLook) {
        match self.draft.validate() {
            Ok(()) if look.fiber != self.draft => look.fiber = self.draft.clone(),
            Ok(()) => {}
            Err(e) => self.message = Some(e.to_string()),
        }
    }
}

fn slider(ui: &mut egui::Ui, label: &str, value: &mut f32, range: std::ops::RangeInclusive<f32>) -> bool {
    ui.add(egui::Slider::new(value, range).text(label)).changed()
}

fn rgb(ui: &mut egui::Ui, label: &str, v: &mut Vec3, range: std::ops::RangeInclusive<f32>) -> bool {
    let mut changed = false;
    ui.label(label);
    for (name, x) in ["r", "g", "b"].iter().zip([&mut v.x, &mut v.y, &mut v.z]) {
        changed |= slider(ui, name, x, range.clone());
    }
    changed
}

/// Linked TT/TRT value: `None` follows the Marschner relation, a checkbox frees it.
fn linked(
    ui: &mut egui::Ui,
    label: &str,
    value: &mut Option<f32>,
    derived: f32,
    range: std::ops::RangeInclusive<f32>,
) -> bool {
    let mut free = value.is_some();
    let mut changed = ui.checkbox(&mut free, format!("free {label}")).changed();
    if free {
        let v = value.get_or_insert(derived);
        changed |= slider(ui, label, v, range);
    } else {
        *value = None;
    }
    changed
}

fn fibre_controls(ui: &mut egui::Ui, f: &mut FiberParams) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        let marschner = matches!(f.model, FiberModel::Marschner(_));
        if ui.selectable_label(marschner, "Marschner").clicked() && !marschner {
            f.model = FiberParams::default().model;
            changed = true;
        }
        if ui.selectable_label(!marschner, "Chiang").clicked() && marschner {
            f.model = FiberModel::Chiang(ChiangLobes::default());
            changed = true;
        }
    });
    match &mut f.model {
        FiberModel::Marschner(m) => {
            let MarschnerLobes {
                alpha_r_deg,
                beta_r_deg,
                ..
            } = m.clone();
            changed |= slider(ui, "α_R (°)", &mut m.alpha_r_deg, -15.0..=5.0);
            changed |= linked(ui, "α_TT (°)", &mut m.alpha_tt_deg, -0.5 * alpha_r_deg, -15.0..=15.0);
            changed |= linked(ui, "α_TRT (°)", &mut m.alpha_trt_deg, -1.5 * alpha_r_deg, -20.0..=20.0);
            changed |= slider(ui, "β_R (°)", &mut m.beta_r_deg, 0.5..=30.0);
            changed |= linked(ui, "β_TT (°)", &mut m.beta_tt_deg, 0.5 * beta_r_deg, 0.5..=30.0);
            changed |= linked(ui, "β_TRT (°)", &mut m.beta_trt_deg, 2.0 * beta_r_deg, 0.5..=60.0);
            changed |= slider(ui, "azimuthal width (°)", &mut m.azimuthal_width_deg, 1.0..=40.0);
        }
        FiberModel::Chiang(c) => {
            changed |= slider(ui, "β_m", &mut c.beta_m, 0.02..=1.0);
            changed |= slider(ui, "β_n", &mut c.beta_n, 0.02..=1.0);
            changed |= slider(ui, "α (°)", &mut c.alpha_deg, -10.0..=10.0);
        }
    }
    ui.separator();
    ui.horizontal(|ui| {
        let kinds: [(&str, Absorption); 3] = [
            ("σ_a", Absorption::SigmaA(f.sigma_a())),
            (
                "melanin",
                Absorption::Melanin {
                    eumelanin: 0.3,
                    pheomelanin: 0.0,
                },
            ),
            ("colour", Absorption::Color(Vec3::new(0.8, 0.6, 0.35))),
        ];
        for (name, default) in kinds {
            let on = std::mem::discriminant(&f.absorption) == std::mem::discriminant(&default);
            if ui.selectable_label(on, name).clicked() && !on {
                f.absorption = default;
                changed = true;
            }
        }
    });
    match &mut f.absorption {
        Absorption::SigmaA(s) => changed |= rgb(ui, "σ_a per unit radius", s, 0.0..=4.0),
        Absorption::Melanin { eumelanin, pheomelanin } => {
            changed |= slider(ui, "eumelanin", eumelanin, 0.0..=10.0);
            changed |= slider(ui, "pheomelanin", pheomelanin, 0.0..=4.0);
        }
        Absorption::Color(c) => {
            let mut rgb = c.to_array();
            changed |= ui.color_edit_button_rgb(&mut rgb).changed();
            *c = Vec3::from_array(rgb).max(Vec3::splat(0.01));
        }
    }
    changed |= slider(ui, "η", &mut f.eta, 1.01..=2.0);
    changed |= slider(ui, "d_f", &mut f.d_f, 0.0..=1.0);
    changed |= slider(ui, "d_b", &mut f.d_b, 0.0..=1.0);
    changed
}

fn preset_controls(ui: &mut egui::Ui, editor: &mut LookEditor) -> bool {
    let mut changed = false;
    ui.horizontal_wrapped(|ui| {
        for (name, _) in presets::SHIPPED {
            if ui.button(name).clicked()
                && let Some(p) = presets::shipped(name)
            {
                editor.draft = p;
                changed = true;
            }
        }
    });
    ui.horizontal(|ui| {
        ui.text_edit_singleline(&mut editor.load_path);
        if ui.button("Load").clicked() {
            changed |= editor.load();
        }
    });
    ui.horizontal(|ui| {
        ui.text_edit_singleline(&mut editor.save_path);
        if ui.button("Save as").clicked() {
            editor.save();
        }
    });
    changed
}

/// The side panel's width at start, logical pixels (the window opens this much wider than the scene's image).
pub const PANEL_WIDTH: f32 = 400.0;

/// Makes each hair camera draw into the part of its window right of `left` (physical pixels, the panel's edge),
/// so that the panel hides none of the view; changed only when the edge moves (a new viewport restarts the
/// image).
fn fit_view_right_of(left: f32, cameras: &mut Query<(&Progressive, &mut Camera)>) {
    for (_, mut camera) in cameras.iter_mut() {
        let Some(target) = camera.physical_target_size() else {
            continue;
        };
        let x = (left.ceil().max(0.0) as u32).min(target.x.saturating_sub(1));
        let (position, size) = (UVec2::new(x, 0), UVec2::new(target.x - x, target.y));
        let now = camera.viewport.as_ref().map(|v| (v.physical_position, v.physical_size));
        if now != Some((position, size)) {
            camera.viewport = Some(Viewport {
                physical_position: position,
                physical_size: size,
                ..default()
            });
        }
    }
}

/// How much of the panel can be seen, for the window self-test: it asks the panel to scroll to its end and
/// reads back where the last line (the stats) lands against the scroll area's visible rect (logical points).
#[derive(Resource, Default, Debug)]
pub struct PanelReach {
    /// Scroll the panel so that its last line shows.
    pub scroll_to_end: bool,
    /// The scroll area's visible rect, its content height and the last line's rect, as last drawn.
    pub seen: Option<(egui::Rect, f32, egui::Rect)>,
}

/// The side panel: look, terms, deep opacity, lights, presets, the Reference view and the stats line.
#[allow(clippy::too_many_arguments)]
pub fn panel(
    mut contexts: EguiContexts,
    mut editor: ResMut<LookEditor>,
    mut look: ResMut<HairLook>,
    mut settings: ResMut<DeepOpacitySettings>,
    mut lights: ResMut<LightRig>,
    bakes: Res<TableBakes>,
    rebuilds: Res<DeepOpacityRebuilds>,
    geometry: Option<Res<HairGeometry>>,
    mut cameras: Query<(&Progressive, &mut Camera)>,
    time: Res<Time>,
    mut reference: Option<ResMut<ReferenceView>>,
    mut reference_texture: Local<Option<(u64, u32, egui::TextureHandle)>>,
    mut auto: Option<ResMut<AutoQuality>>,
    mut detail: ResMut<StrandDetail>,
    (chart, mut reach): (Option<Res<view_chart::ViewChart>>, Option<ResMut<PanelReach>>),
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let mut draft_changed = false;
    let mut terms = look.terms;
    let mut layers = settings.layers;
    let mut dom = settings.clone();
    let mut rig = lights.0.clone();
    let mut step = detail.step;
    let mut root = egui::Ui::new(
        ctx.clone(),
        "lookdev_root".into(),
        egui::UiBuilder::new()
            .layer_id(egui::LayerId::background())
            .max_rect(ctx.viewport_rect()),
    );
    if let Some(view) = reference.as_deref() {
        reference_view::overlay(&root, view, &mut reference_texture);
    }
    let panel = egui::Panel::left("lookdev").resizable(true).default_size(PANEL_WIDTH).show(&mut root, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("Fibre");
            draft_changed |= fibre_controls(ui, &mut editor.draft);
            ui.heading("Terms");
            ui.checkbox(&mut terms.local_backscatter, "local backscatter (d_b f_back)");
            ui.checkbox(&mut terms.global_forward, "global forward scattering");
            ui.add_enabled(
                terms.global_forward,
                egui::Checkbox::new(&mut terms.cone_forward, "forward light along the cone"),
            );
            ui.checkbox(&mut terms.all_orders, "A_b and T_f over all orders");
            if ui.button("single scattering only").clicked() {
                terms = Terms::SINGLE;
            }
            ui.heading("Deep opacity");
            ui.add(egui::Slider::new(&mut layers, 1..=8).text("layers"));
            ui.checkbox(&mut dom.span_hair, "layers span the hair (each twice the one before)");
            if !dom.span_hair {
                ui.label("layer ends past the first hair (mm)");
                for k in 0..layers as usize {
                    let mut mm = dom.layer_ends[k] * 1e3;
                    if ui.add(egui::DragValue::new(&mut mm).range(0.1..=500.0).speed(0.1).prefix(format!("layer {}: ", k + 1))).changed() {
                        dom.set_layer_end(k, mm / 1e3);
                    }
                }
            }
            ui.heading("Quality");
            ui.add(egui::Slider::new(&mut step, 1..=8).text("strand detail: every k-th strand, k× wide"));
            if let Some(auto) = auto.as_deref_mut() {
                auto_quality::controls(ui, auto);
            }
            ui.heading("Lights");
            for (k, l) in rig.iter_mut().enumerate() {
                let kind = if l.distance.is_some() { "point" } else { "directional" };
                ui.label(format!("light {k} ({kind})"));
                slider(ui, "azimuth (°)", &mut l.azimuth_deg, -180.0..=180.0);
                slider(ui, "elevation (°)", &mut l.elevation_deg, -89.0..=89.0);
                match l.distance.as_mut() {
                    Some(distance) => {
                        slider(ui, "distance (m)", distance, 0.05..=5.0);
                        slider(ui, "intensity (W/sr)", &mut l.intensity, 0.0..=5.0);
                    }
                    None => {
                        slider(ui, "intensity (W/m²)", &mut l.intensity, 0.0..=20.0);
                    }
                }
            }
            if let Some(view) = reference.as_deref_mut() {
                ui.heading("Reference");
                reference_view::controls(ui, view);
                if let (true, Some(chart)) = (view.enabled, chart.as_deref()) {
                    view_chart::show(ui, chart);
                }
            }
            ui.heading("Presets");
            draft_changed |= preset_controls(ui, &mut editor);
            if let Some(m) = &editor.message {
                ui.colored_label(egui::Color32::from_rgb(230, 160, 60), m);
            }
            ui.separator();
            let (strands, segments) = geometry.as_deref().map_or((0, 0), |g| g.drawn);
            if let Some((p, _)) = cameras.iter().next() {
                ui.label(if p.converged() {
                    format!("{} samples: converged (the hair is not redrawn until something changes)", p.samples)
                } else {
                    format!("sample {} of {}", p.samples, p.target)
                });
            }
            let stats = ui.label(format!(
                "frame {:.1} ms · bake {:.1} ms ({} bakes) · deep-opacity rebuild ≈ {:.0} ms ({} rebuilds) · {} strands, {} segments",
                time.delta_secs() * 1e3,
                bakes.last_ms,
                bakes.finished,
                rebuilds.last_ms,
                rebuilds.count,
                strands,
                segments
            ));
            if reach.as_ref().is_some_and(|r| r.scroll_to_end) {
                stats.scroll_to_me(Some(egui::Align::Max));
            }
            stats.rect
        })
    });
    if let Some(reach) = reach.as_deref_mut() {
        let scroll = &panel.inner;
        reach.seen = Some((scroll.inner_rect, scroll.content_size.y, scroll.inner));
    }
    fit_view_right_of(panel.response.rect.right() * ctx.pixels_per_point(), &mut cameras);
    if draft_changed {
        editor.message = None;
        editor.commit(&mut look);
    }
    dom.layers = layers;
    let manual = terms != look.terms || dom != *settings || step != detail.step;
    if let (true, Some(auto)) = (manual, auto.as_deref_mut()) {
        auto.turn_off("Auto is off: a planned setting was changed by hand");
    }
    if terms != look.terms {
        look.terms = terms;
    }
    detail.set_if_neq(StrandDetail { step });
    settings.set_if_neq(dom);
    lights.set_if_neq(LightRig(rig));
    Ok(())
}
