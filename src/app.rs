//! The lookdev window: the scene's groom re-lit live, an orbiting camera, orbiting lights and the egui panel.
//! `run` with no scene opens the embedded default groom and look.

use std::path::PathBuf;

use bevy::camera::visibility::RenderLayers;
use bevy::camera::{CameraOutputMode, Hdr};
use bevy::core_pipeline::prepass::DepthPrepass;
use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::input::mouse::{AccumulatedMouseMotion, AccumulatedMouseScroll};
use bevy::prelude::*;
use bevy::render::render_resource::BlendState;
use bevy::render::view::screenshot::{Screenshot, save_to_disk};
use bevy_egui::input::EguiWantsInput;
use bevy_egui::{EguiGlobalSettings, EguiPlugin, EguiPrimaryContextPass, PrimaryEguiContext};

use crate::render::HairRenderPlugin;
use crate::render::deep_opacity::DeepOpacitySettings;
use crate::render::hair::{HairAssets, HairGeometry, HeadDrawn, spawn_hair, spawn_head};
use crate::render::headless::{RenderError, RenderRequest};
use crate::render::lights::HairLight;
use crate::render::material::{HeadMaterial, MAX_LIGHTS};
use crate::render::progressive::{DEFAULT_SAMPLES, Progressive, progressive_camera};
use crate::rig::{LightControl, LightRig, ViewRig, from_angles};
use crate::ui::auto_quality::{AutoQuality, AutoQualityPlugin};
use crate::ui::reference_view::{ReferenceSource, ReferenceView, ReferenceViewPlugin};
use crate::ui::{self, LookEditor};

/// How to start the app.
#[derive(Clone, Debug, Default)]
pub struct AppOptions {
    /// Scene to open; the embedded default when `None`.
    pub scene: Option<PathBuf>,
    /// Self-test: screenshot, change β_R as the slider does, screenshot again, then (given a third path) turn the
    /// Reference view on, wait for its samples and error, flip to it, screenshot it, turn Auto on, wait for its
    /// plan, scroll the panel to its end and print where its last line lands, exit.
    pub screenshot_test: Option<ScreenshotPaths>,
}

#[derive(Resource)]
struct StartupRequest(RenderRequest);

/// Where the window self-test writes its screenshots.
#[derive(Clone, Debug)]
pub struct ScreenshotPaths {
    /// The converged first image.
    pub before: PathBuf,
    /// After the β change.
    pub after: PathBuf,
    /// The Reference view flipped in, if asked for.
    pub reference: Option<PathBuf>,
}

/// Samples per pixel the self-test's reference waits for.
const SELF_TEST_REFERENCE_SPP: u32 = 4;

#[derive(Resource)]
struct ScreenshotTest {
    paths: ScreenshotPaths,
    /// Frames since everything was drawn (or since the last step).
    frame: u32,
    /// 0: waiting for the first image, 1: the slider change, 2: waiting for the new tables, 3: for the files (and
    /// the reference's samples), 4: the flipped reference's file, 5: Auto's plan, 6: its redraw.
    phase: u8,
}

/// Opens the window and runs until it is closed.
pub fn run(options: AppOptions) -> Result<(), RenderError> {
    let request = match &options.scene {
        Some(path) => RenderRequest::from_scene(path)?,
        None => RenderRequest::embedded_default(),
    }
    .checked()?;
    let c = &request.camera;
    let offset = c.position - c.target;
    let rig = ViewRig {
        target: c.target,
        distance: offset.length(),
        azimuth_deg: offset.x.atan2(offset.z).to_degrees(),
        elevation_deg: (offset.y / offset.length()).asin().to_degrees(),
        fov_y_deg: c.fov_y_deg,
    };
    let (lo, hi) = request.strands.bounds();
    let pivot = 0.5 * (lo + hi);
    // The lights the window draws (`spawn_hair` warns about any past the first MAX_LIGHTS).
    let drawn = request.lights.iter().take(MAX_LIGHTS);
    let lights = LightRig(drawn.map(|l| LightControl::of(l, pivot)).collect());
    // The scene's image beside the panel (which may grow wider than this, leaving the view less).
    let panel = ui::PANEL_WIDTH as u32;
    let window_size = (
        request.camera.resolution.0 + panel,
        request.camera.resolution.1.max(600),
    );
    let mut app = App::new();
    app.add_plugins(DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title: "hair-lookdev".into(),
            resolution: window_size.into(),
            ..default()
        }),
        ..default()
    }))
    .add_plugins(EguiPlugin::default())
    .insert_resource(EguiGlobalSettings {
        auto_create_primary_context: false,
        ..default()
    })
    .add_plugins((HairRenderPlugin, ReferenceViewPlugin, AutoQualityPlugin))
    .insert_resource(request.look.clone())
    .insert_resource(request.deep_opacity.clone())
    .insert_resource(LookEditor::new(&request.look.fiber))
    .insert_resource(ClearColor(Color::linear_rgb(
        request.background.x,
        request.background.y,
        request.background.z,
    )))
    .insert_resource(rig)
    .insert_resource(lights)
    .insert_resource(AutoQuality::with_full_theta(request.look.dims.theta))
    .insert_resource(StartupRequest(request))
    .add_systems(Startup, (setup, reference_source).chain())
    .add_systems(Update, (orbit_with_mouse, apply_view, apply_lights, flip_reference))
    .add_systems(EguiPrimaryContextPass, ui::panel);
    if let Some(paths) = options.screenshot_test {
        app.insert_resource(ScreenshotTest {
            paths,
            frame: 0,
            phase: 0,
        })
        .init_resource::<ui::PanelReach>()
        .add_systems(Update, screenshot_test);
    }
    app.run();
    Ok(())
}

fn setup(
    mut commands: Commands,
    start: Res<StartupRequest>,
    settings: Res<DeepOpacitySettings>,
    mut assets: HairAssets,
    mut heads: ResMut<Assets<HeadMaterial>>,
) {
    let r = &start.0;
    spawn_hair(&mut commands, &mut assets, &r.strands, &r.lights, &settings);
    if let Some(head) = &r.head {
        spawn_head(&mut commands, &mut assets, &mut heads, head);
    }
    commands.spawn((
        Camera3d::default(),
        Camera { order: 0, ..default() },
        Hdr,
        // x/(1 + x) per channel: what `render` writes as PNG, and the Reference view's flip shows like for like.
        Tonemapping::Reinhard,
        Msaa::Off,
        DepthPrepass,
        progressive_camera(DEFAULT_SAMPLES),
        Transform::default(),
    ));
    // The panel's own camera over the whole window, drawn after the hair's (whose viewport is the part of the
    // window right of the panel, `ui::panel`): it renders nothing but egui and clears nothing.
    commands.spawn((
        Camera2d,
        Camera {
            order: 1,
            output_mode: CameraOutputMode::Write {
                blend_state: Some(BlendState::ALPHA_BLENDING),
                clear_color: ClearColorConfig::None,
            },
            clear_color: ClearColorConfig::Custom(Color::NONE),
            ..default()
        },
        RenderLayers::none(),
        PrimaryEguiContext,
    ));
}

/// The Reference view's source: the groom `spawn_hair` keeps (shared, not copied), the head and background.
fn reference_source(mut commands: Commands, start: Res<StartupRequest>, geometry: Res<HairGeometry>) {
    let r = &start.0;
    commands.insert_resource(ReferenceSource::new(
        geometry.strands.clone(),
        r.head.clone(),
        r.background,
    ));
}

/// Left drag orbits the camera, right drag orbits the first light, the wheel zooms (not over the panel).
fn orbit_with_mouse(
    buttons: Res<ButtonInput<MouseButton>>,
    motion: Res<AccumulatedMouseMotion>,
    scroll: Res<AccumulatedMouseScroll>,
    egui: Option<Res<EguiWantsInput>>,
    mut rig: ResMut<ViewRig>,
    mut lights: ResMut<LightRig>,
) {
    if egui.is_some_and(|e| e.wants_any_pointer_input()) {
        return;
    }
    if buttons.pressed(MouseButton::Left) && motion.delta != Vec2::ZERO {
        rig.azimuth_deg -= 0.3 * motion.delta.x;
        rig.elevation_deg = (rig.elevation_deg + 0.3 * motion.delta.y).clamp(-85.0, 85.0);
    }
    if buttons.pressed(MouseButton::Right)
        && motion.delta != Vec2::ZERO
        && let Some(light) = lights.0.first_mut()
    {
        light.azimuth_deg = (light.azimuth_deg - 0.3 * motion.delta.x + 180.0).rem_euclid(360.0) - 180.0;
        light.elevation_deg = (light.elevation_deg + 0.3 * motion.delta.y).clamp(-89.0, 89.0);
    }
    if scroll.delta.y != 0.0 {
        rig.distance = (rig.distance * (1.0 - 0.1 * scroll.delta.y)).clamp(0.05, 50.0);
    }
}

/// R (not while typing in the panel) flips the window between the real-time image and the reference.
fn flip_reference(keys: Res<ButtonInput<KeyCode>>, egui: Option<Res<EguiWantsInput>>, mut view: ResMut<ReferenceView>) {
    if keys.just_pressed(KeyCode::KeyR) && !egui.is_some_and(|e| e.wants_any_keyboard_input()) {
        view.flip();
    }
}

fn apply_view(rig: Res<ViewRig>, mut camera: Query<(&mut Transform, &mut Projection), With<Progressive>>) {
    if !rig.is_changed() {
        return;
    }
    for (mut t, mut p) in &mut camera {
        let eye = rig.target + rig.distance * from_angles(rig.azimuth_deg, rig.elevation_deg);
        *t = Transform::from_translation(eye).looking_at(rig.target, Vec3::Y);
        if let Projection::Perspective(pp) = p.as_mut() {
            pp.fov = rig.fov_y_deg.to_radians();
        }
    }
}

fn apply_lights(rig: Res<LightRig>, mut lights: Query<&mut HairLight>) {
    if !rig.is_changed() {
        return;
    }
    for (control, mut light) in rig.0.iter().zip(&mut lights) {
        // Compare on a copy: writing through `Mut` would mark the light changed and rebuild its maps.
        let mut edited = light.clone();
        control.apply(&mut edited);
        light.set_if_neq(edited);
    }
}

/// For the self-test: where the hair camera draws in the window and where the head's outline falls, window pixels
/// (`view: x y w h`, `head: x y r` for a sphere head).
fn print_view_geometry(camera: &Query<(&Camera, &GlobalTransform), With<Progressive>>, head: Option<&HeadDrawn>) {
    let Some((camera, at)) = camera.iter().next() else {
        return;
    };
    if let Some(r) = camera.logical_viewport_rect() {
        println!("view: {} {} {} {}", r.min.x, r.min.y, r.width(), r.height());
    }
    let Some(crate::head::HeadShape::Sphere(sphere)) = head.map(|h| &h.head) else {
        return;
    };
    let rim = sphere.centre + sphere.radius * at.right().as_vec3();
    if let (Ok(c), Ok(e)) = (
        camera.world_to_viewport(at, sphere.centre),
        camera.world_to_viewport(at, rim),
    ) {
        println!("head: {} {} {}", c.x, c.y, c.distance(e));
    }
}

/// Screenshot once everything is drawn and the image has converged, then a β change through the panel's own
/// path, screenshot again, exit.
#[allow(clippy::too_many_arguments)]
fn screenshot_test(
    mut commands: Commands,
    mut test: ResMut<ScreenshotTest>,
    mut editor: ResMut<LookEditor>,
    mut look: ResMut<crate::render::luts::HairLook>,
    bakes: Res<crate::render::luts::TableBakes>,
    settled: Res<crate::render::deep_opacity::PipelinesSettled>,
    maps: Query<&crate::render::deep_opacity::DeepOpacityMaps>,
    cameras: Query<&crate::render::progressive::Progressive>,
    mut reference: ResMut<ReferenceView>,
    mut auto: ResMut<AutoQuality>,
    mut exit: MessageWriter<AppExit>,
    hair_camera: Query<(&Camera, &GlobalTransform), With<Progressive>>,
    head: Option<Res<HeadDrawn>>,
    mut reach: ResMut<ui::PanelReach>,
) {
    let drawn = settled.0.load(std::sync::atomic::Ordering::Relaxed)
        && maps.iter().all(|m| m.frames_left == 0)
        && cameras.iter().all(|p| p.converged());
    test.frame = if drawn || test.phase >= 1 { test.frame + 1 } else { 0 };
    if test.frame < 20 {
        return;
    }
    match test.phase {
        0 if bakes.finished >= 1 => {
            commands
                .spawn(Screenshot::primary_window())
                .observe(save_to_disk(test.paths.before.clone()));
            print_view_geometry(&hair_camera, head.as_deref());
            (test.phase, test.frame) = (1, 0);
        }
        1 => {
            if let crate::fiber::FiberModel::Marschner(m) = &mut editor.draft.model {
                m.beta_r_deg = 2.0;
            }
            if let crate::fiber::FiberModel::Chiang(c) = &mut editor.draft.model {
                c.beta_m = 0.1;
            }
            editor.commit(&mut look);
            (test.phase, test.frame) = (2, 0);
        }
        2 if bakes.finished >= 2 && drawn => {
            commands
                .spawn(Screenshot::primary_window())
                .observe(save_to_disk(test.paths.after.clone()));
            (test.phase, test.frame) = (3, 0);
            if test.paths.reference.is_some() {
                (reference.enabled, reference.settle_s) = (true, 0.0);
                reference.target_spp = SELF_TEST_REFERENCE_SPP;
            }
        }
        3 if test.paths.reference.is_none() && test.frame > 60 => {
            exit.write(AppExit::Success);
        }
        3 if reference
            .reference
            .as_ref()
            .is_some_and(|r| r.spp >= SELF_TEST_REFERENCE_SPP)
            && (reference.error.is_some() || reference.problem.is_some()) =>
        {
            match (reference.error, &reference.problem) {
                (Some(e), _) => println!(
                    "reference view: {SELF_TEST_REFERENCE_SPP} spp, real-time bias {:+.4}, 8x8-block RMSE {:.4}",
                    e.bias, e.block_rmse
                ),
                (None, p) => println!("reference view: no error ({p:?})"),
            }
            reference.flip();
            (test.phase, test.frame) = (4, 0);
        }
        4 if test.frame == 20 => {
            if let Some(path) = test.paths.reference.clone() {
                commands.spawn(Screenshot::primary_window()).observe(save_to_disk(path));
            }
        }
        4 if test.frame > 80 => {
            reference.enabled = false;
            auto.enabled = true;
            (test.phase, test.frame) = (5, 0);
        }
        5 if auto.plan.is_some() => {
            if let Some(plan) = &auto.plan {
                let decisions: Vec<&str> = plan.choices.iter().map(|c| c.decision.as_str()).collect();
                println!("auto plan: {:.4} error; {}", plan.error, decisions.join("; "));
            }
            (test.phase, test.frame) = (6, 0);
        }
        6 if test.frame > 20 => {
            reach.scroll_to_end = true;
            (test.phase, test.frame) = (7, 0);
        }
        7 if test.frame > 20 => {
            if let Some((visible, content, last)) = reach.seen {
                println!(
                    "panel: {} {} {content} {} {}",
                    visible.top(),
                    visible.bottom(),
                    last.top(),
                    last.bottom()
                );
            }
            exit.write(AppExit::Success);
        }
        _ => {}
    }
}
