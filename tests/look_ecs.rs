//! Headless ECS tests of the lookdev logic (no renderer): bakes happen once per edit and never while idle,
//! deep opacity maps rebuild once per light move, presets load and save without harming the current look, and a
//! progressive camera converges, idles, and restarts on any change, and the Reference view follows the view.

use std::time::{Duration, Instant};

use bevy::asset::AssetPlugin;
use bevy::prelude::*;
use bevy::render::camera::TemporalJitter;
use hair_lookdev::dual::Terms;
use hair_lookdev::fiber::FiberModel;
use hair_lookdev::presets;
use hair_lookdev::render::LookPlugin;
use hair_lookdev::render::deep_opacity::{DeepOpacityRebuilds, DeepOpacitySettings, HairBounds};
use hair_lookdev::render::hair::{HairAssets, HairGroom, HairMaterialHandle, StrandDetail, spawn_hair};
use hair_lookdev::render::lights::{HairLight, LightSource};
use hair_lookdev::render::luts::{HairLook, LobeConstants, TableBakes};
use hair_lookdev::render::material::HairMaterial;
use hair_lookdev::render::progressive::{Progressive, SampleSums};
use hair_lookdev::strands::Strands;
use hair_lookdev::ui::LookEditor;
use hair_lookdev::ui::auto_quality::{AutoQuality, AutoQualityPlugin};
use hair_lookdev::ui::reference_view::{ReferenceSource, ReferenceView, ReferenceViewPlugin};
use hair_lookdev::ui::view_chart::ViewChart;

fn app() -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, AssetPlugin::default(), LookPlugin));
    let strands = Strands::from_polylines(
        [&[Vec3::ZERO, Vec3::new(0.0, -0.1, 0.0), Vec3::new(0.01, -0.2, 0.0)][..]],
        4e-5,
    );
    let lights = vec![
        HairLight {
            source: LightSource::Directional(Vec3::Z),
            power: Vec3::ONE,
            deep_opacity: true,
        },
        HairLight {
            source: LightSource::Directional(Vec3::X),
            power: Vec3::ONE,
            deep_opacity: true,
        },
    ];
    app.add_systems(
        Startup,
        move |mut commands: Commands, mut assets: HairAssets, settings: Res<DeepOpacitySettings>| {
            spawn_hair(&mut commands, &mut assets, &strands, &lights, &settings);
        },
    );
    app
}

/// Updates until `done` holds (bakes run on the async compute pool), at most 10 s.
fn update_until(app: &mut App, done: impl Fn(&World) -> bool) {
    update_until_s(app, 10, done);
}

/// Updates until `done` holds, at most `seconds`.
fn update_until_s(app: &mut App, seconds: u64, done: impl Fn(&World) -> bool) {
    let start = Instant::now();
    while !done(app.world()) {
        assert!(start.elapsed() < Duration::from_secs(seconds), "timed out");
        app.update();
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn bakes(app: &App) -> TableBakes {
    *app.world().resource::<TableBakes>()
}

fn rebuilds(app: &App) -> u64 {
    app.world().resource::<DeepOpacityRebuilds>().count
}

#[test]
fn one_bake_per_edit_and_the_tables_reach_the_material() {
    let mut app = app();
    update_until(&mut app, |w| w.resource::<TableBakes>().finished == 1);
    for _ in 0..20 {
        app.update();
    }
    assert_eq!(bakes(&app).started, 1, "no bake while nothing changes");
    let mut fiber = app.world().resource::<HairLook>().fiber.clone();
    if let FiberModel::Marschner(m) = &mut fiber.model {
        m.alpha_r_deg = -9.0;
    }
    app.world_mut().resource_mut::<HairLook>().fiber = fiber.clone();
    update_until(&mut app, |w| w.resource::<TableBakes>().finished == 2);
    for _ in 0..20 {
        app.update();
    }
    assert_eq!(bakes(&app).started, 2, "exactly one bake for one edit");
    let handle = app.world().resource::<HairMaterialHandle>().0.clone();
    let material = app
        .world()
        .resource::<Assets<HairMaterial>>()
        .get(&handle)
        .unwrap()
        .clone();
    let expect = LobeConstants::of(&hair_lookdev::fiber::Fiber::new(&fiber));
    assert_eq!(
        material.uniform.lobe_alpha, expect.alpha,
        "the new tables' lobes reach the material"
    );
    assert!(
        app.world()
            .resource::<Assets<bevy::render::storage::ShaderBuffer>>()
            .get(&material.tables)
            .is_some()
    );
}

/// A drag of 60 slider steps during a slow bake (tables 4× finer on every axis): at most one bake is ever in
/// flight, the edits coalesce into a handful of bakes, and the last edit's tables are the ones that land.
/// Without the in-flight check every step would start a bake; without coalescing, 60 would run.
#[test]
fn a_drag_during_a_slow_bake_coalesces_and_the_last_edit_lands() {
    let mut app = app();
    update_until(&mut app, |w| w.resource::<TableBakes>().finished == 1);
    let d = hair_lookdev::dual::TableDims::default();
    let fine = hair_lookdev::dual::TableDims {
        theta: 4 * d.theta,
        phi: 4 * d.phi,
        h: 4 * d.h,
    };
    app.world_mut().resource_mut::<HairLook>().dims = fine;
    let mut editor = LookEditor::new(&app.world().resource::<HairLook>().fiber);
    for step in 0..60 {
        if let FiberModel::Marschner(m) = &mut editor.draft.model {
            m.beta_r_deg = 5.0 + 0.1 * step as f32;
        }
        let mut look = app.world().resource::<HairLook>().clone();
        editor.commit(&mut look);
        app.world_mut().insert_resource(look);
        app.update();
        let b = bakes(&app);
        assert!(
            b.started - b.finished <= 1,
            "step {step}: more than one bake in flight: {b:?}"
        );
    }
    let last = app.world().resource::<HairLook>().fiber.clone();
    let settled = |w: &World| {
        let b = w.resource::<TableBakes>();
        b.started == b.finished && w.resource::<hair_lookdev::render::luts::CurrentTables>().0.dims == fine
    };
    // The bake queued behind the slow one starts only when that one finishes: wait for both.
    let start = Instant::now();
    while !(settled(app.world()) && {
        app.update();
        settled(app.world())
    }) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "timed out: {:?}",
            bakes(&app)
        );
        app.update();
        std::thread::sleep(Duration::from_millis(2));
    }
    let b = bakes(&app);
    assert!(
        (2..=6).contains(&b.started),
        "60 edits during a slow bake started {b:?}"
    );
    let tables = app
        .world()
        .resource::<hair_lookdev::render::luts::CurrentTables>()
        .0
        .clone();
    assert_eq!(
        tables.fiber.lobe_shapes(),
        hair_lookdev::fiber::Fiber::new(&last).lobe_shapes(),
        "the final tables are for the final slider position"
    );
    println!("bakes {b:?}");
}

#[test]
fn moving_a_light_rebuilds_its_maps_exactly_once() {
    let mut app = app();
    app.update();
    app.update();
    let initial = rebuilds(&app);
    assert_eq!(initial, 2, "each light's maps are built once at start");
    for _ in 0..10 {
        app.update();
    }
    assert_eq!(rebuilds(&app), initial, "no rebuild while nothing moves");
    let mut q = app.world_mut().query::<&mut HairLight>();
    let mut first = q.iter_mut(app.world_mut()).next().unwrap();
    first.source = LightSource::Directional(Vec3::new(0.0, 0.6, 0.8));
    for _ in 0..10 {
        app.update();
    }
    assert_eq!(rebuilds(&app), initial + 1, "one light moved: one rebuild");
    app.world_mut().resource_mut::<DeepOpacitySettings>().layers = 6;
    app.update();
    assert_eq!(rebuilds(&app), initial + 3, "a settings change rebuilds every light");
}

/// The panel's Load and Save as (the same `LookEditor` methods its buttons call): a missing file, a preset with
/// a NaN and an unwritable target each give a message naming the file, leave the draft and the committed look
/// as they were, and leave a file already at the target untouched; a good save and load round-trip, and a good
/// load reaches the look when committed.
#[test]
fn panel_load_and_save_report_failures_and_change_nothing() {
    let dir = std::env::temp_dir().join(format!("hair-lookdev-panel-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut app = app();
    app.update();
    let look_before = app.world().resource::<HairLook>().clone();
    let mut editor = LookEditor::new(&look_before.fiber);
    let draft_before = editor.draft.clone();
    let commit = |editor: &mut LookEditor, app: &mut App| {
        let mut look = app.world().resource::<HairLook>().clone();
        editor.commit(&mut look);
        app.world_mut().insert_resource(look);
        app.update();
    };

    editor.load_path = dir.join("missing.fiber.ron").display().to_string();
    assert!(!editor.load());
    let m = editor.message.clone().unwrap();
    assert!(m.contains("missing.fiber.ron"), "{m}");
    let nan = dir.join("nan.fiber.ron");
    std::fs::write(
        &nan,
        "(model: Chiang((beta_m: NaN)), absorption: SigmaA((0.1, 0.1, 0.1)))",
    )
    .unwrap();
    editor.load_path = nan.display().to_string();
    assert!(!editor.load());
    let m = editor.message.clone().unwrap();
    assert!(m.contains("nan.fiber.ron") && m.contains("beta_m"), "{m}");
    assert_eq!(editor.draft, draft_before, "a failed load leaves the draft");
    commit(&mut editor, &mut app);
    assert_eq!(
        app.world().resource::<HairLook>().fiber,
        look_before.fiber,
        "and the look"
    );

    // Save as onto a directory fails, naming it; a good file already there is kept byte for byte.
    let target = dir.join("kept.fiber.ron");
    presets::save(&target, &presets::shipped("brown").unwrap()).unwrap();
    let kept = std::fs::read(&target).unwrap();
    editor.save_path = dir.display().to_string();
    editor.save();
    let m = editor.message.clone().unwrap();
    assert!(m.contains(&dir.display().to_string()) && !m.starts_with("saved"), "{m}");
    assert_eq!(std::fs::read(&target).unwrap(), kept);

    // The good path: save, then load it back into another editor.
    editor.save_path = dir.join("mine.fiber.ron").display().to_string();
    editor.save();
    assert!(editor.message.as_deref().unwrap().starts_with("saved"));
    let mut other = LookEditor::new(&presets::shipped("brown").unwrap());
    other.load_path = editor.save_path.clone();
    assert!(other.load() && other.message.is_none());
    assert_eq!(other.draft, editor.draft);

    // A good load reaches the look once committed.
    editor.load_path = target.display().to_string();
    assert!(editor.load());
    commit(&mut editor, &mut app);
    assert_eq!(
        app.world().resource::<HairLook>().fiber,
        presets::shipped("brown").unwrap()
    );
}

/// The lookdev app with a progressive camera of `target` samples.
fn app_with_camera(target: u32) -> App {
    let mut app = app();
    app.world_mut().spawn((
        Progressive::new(target),
        TemporalJitter::default(),
        Transform::from_xyz(0.0, -0.1, -0.5).looking_at(Vec3::new(0.0, -0.1, 0.0), Vec3::Y),
        Projection::default(),
    ));
    app
}

fn camera(app: &mut App) -> (Progressive, Vec2) {
    let mut q = app.world_mut().query::<(&Progressive, &TemporalJitter)>();
    let (p, j) = q.single(app.world()).unwrap();
    (*p, j.offset)
}

fn hair_shown(app: &mut App) -> bool {
    let mut q = app.world_mut().query_filtered::<&Visibility, With<HairGroom>>();
    *q.single(app.world()).unwrap() != Visibility::Hidden
}

/// Updates until the tables are in and the maps drawn, then until the camera has converged; returns the frames
/// accumulation took.
fn converge(app: &mut App) -> u32 {
    update_until(app, |w| w.resource::<TableBakes>().finished >= 1);
    let mut frames = 0;
    while !camera(app).0.converged() {
        app.update();
        frames += 1;
        assert!(frames < 1000, "never converged: {:?}", camera(app).0);
    }
    frames
}

/// Nothing changing, each frame adds one sample at a new sub-pixel offset until the target; then frames add
/// nothing, the hair is no longer drawn, and no bake or rebuild happens.
#[test]
fn accumulation_converges_then_idles() {
    let mut app = app_with_camera(16);
    converge(&mut app);
    // From a fresh restart: exactly `target` frames, each a new offset.
    app.world_mut()
        .query::<&mut Transform>()
        .iter_mut(app.world_mut())
        .for_each(|mut t| t.translation.x += 0.01);
    let mut offsets = Vec::new();
    for k in 1..=16 {
        app.update();
        let (p, offset) = camera(&mut app);
        assert_eq!((p.samples, p.adding), (k, true), "frame {k}");
        assert!(hair_shown(&mut app), "the hair is drawn while samples are added");
        offsets.push(offset);
    }
    offsets.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    offsets.dedup();
    assert_eq!(offsets.len(), 16, "every sample at its own offset");
    let (b, r) = (bakes(&app), rebuilds(&app));
    for _ in 0..30 {
        app.update();
        let (p, _) = camera(&mut app);
        assert!(p.converged() && !p.adding, "idle frames add nothing: {p:?}");
        assert!(!hair_shown(&mut app), "idle frames do not draw the hair");
    }
    assert_eq!((bakes(&app), rebuilds(&app)), (b, r), "no bake or rebuild while idle");
}

/// Each kind of change restarts accumulation on the next frame: the camera, a light (its maps are redrawn), the
/// look (once its tables land), the deep-opacity settings and the groom (its mesh edited).
#[test]
fn any_change_restarts_accumulation() {
    let mut app = app_with_camera(8);
    type Edit = Box<dyn Fn(&mut World)>;
    let edits: [(&str, Edit); 5] = [
        (
            "camera",
            Box::new(|w| {
                w.query::<&mut Transform>()
                    .iter_mut(w)
                    .for_each(|mut t| t.rotate_y(0.01));
            }),
        ),
        (
            "light",
            Box::new(|w| {
                w.query::<&mut HairLight>().iter_mut(w).next().unwrap().source =
                    LightSource::Directional(Vec3::new(0.0, 0.6, 0.8));
            }),
        ),
        (
            "look",
            Box::new(|w| {
                let mut look = w.resource_mut::<HairLook>();
                if let FiberModel::Marschner(m) = &mut look.fiber.model {
                    m.alpha_r_deg = -8.0;
                }
            }),
        ),
        (
            "deep opacity",
            Box::new(|w| w.resource_mut::<DeepOpacitySettings>().layers = 3),
        ),
        (
            "groom",
            Box::new(|w| {
                let mesh = w
                    .query_filtered::<&Mesh3d, With<HairGroom>>()
                    .single(w)
                    .unwrap()
                    .0
                    .clone();
                let mut meshes = w.resource_mut::<Assets<Mesh>>();
                meshes.get_mut(&mesh).unwrap().translate_by(Vec3::new(1e-4, 0.0, 0.0));
            }),
        ),
    ];
    for (what, edit) in edits {
        converge(&mut app);
        edit(app.world_mut());
        let mut restarted = false;
        // A look's tables bake off the frame (a fraction of a second, more on a loaded machine).
        let deadline = std::time::Instant::now() + Duration::from_secs(30);
        while std::time::Instant::now() < deadline {
            app.update();
            if camera(&mut app).0.samples == 1 {
                restarted = true;
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        assert!(restarted, "{what}: accumulation did not restart");
        assert!(hair_shown(&mut app), "{what}: the hair is drawn again");
    }
}

/// No image counts as converged without its look's tables: none before the first tables land, and new tables
/// restart the image in the frame they land (the material's own event arrives a frame later, when the image of
/// the old look would already read as converged: the chart and the Reference view would take it).
#[test]
fn no_converged_image_without_the_looks_tables() {
    let mut app = app_with_camera(4);
    for edit in 0..2 {
        let before = bakes(&app).finished;
        let deadline = std::time::Instant::now() + Duration::from_secs(30);
        loop {
            assert!(std::time::Instant::now() < deadline, "bake {edit} did not land");
            app.update();
            let p = camera(&mut app).0;
            if bakes(&app).finished > before {
                assert_eq!(
                    (p.samples, p.adding),
                    (1, true),
                    "bake {edit}: its frame restarts the image"
                );
                break;
            }
            assert!(edit > 0 || !p.converged(), "converged before the first tables: {p:?}");
            std::thread::sleep(Duration::from_millis(2));
        }
        converge(&mut app);
        let mut look = app.world_mut().resource_mut::<HairLook>();
        if let FiberModel::Marschner(m) = &mut look.fiber.model {
            m.alpha_r_deg = -8.0;
        }
    }
}

/// The lookdev app with a window-sized camera (as the render world would size its sums), the Reference view on
/// and the groom as its source.
fn app_with_reference() -> App {
    let mut app = app_with_camera(4);
    app.add_plugins(ReferenceViewPlugin);
    let lines: Vec<Vec<Vec3>> = (0..200)
        .map(|k| {
            let x = -0.06 + 0.0006 * k as f32;
            vec![
                Vec3::new(x, 0.0, 0.0),
                Vec3::new(x, -0.1, 0.0),
                Vec3::new(x + 0.01, -0.2, 0.0),
            ]
        })
        .collect();
    let strands = Strands::from_polylines(lines.iter().map(Vec::as_slice), 4e-4);
    app.insert_resource(ReferenceSource::new(
        std::sync::Arc::new(strands),
        None,
        Vec3::splat(0.05),
    ));
    let world = app.world_mut();
    let entity = world
        .query_filtered::<Entity, With<Progressive>>()
        .single(world)
        .unwrap();
    let transform = Transform::from_xyz(0.0, -0.1, -0.25).looking_at(Vec3::new(0.0, -0.1, 0.0), Vec3::Y);
    world.entity_mut(entity).insert((
        transform,
        GlobalTransform::from(transform),
        SampleSums {
            size: UVec2::new(24, 16),
            buffer: Handle::default(),
        },
    ));
    let mut view = world.resource_mut::<ReferenceView>();
    (view.enabled, view.settle_s, view.target_spp) = (true, 0.0, 8);
    app
}

/// Samples per pixel of the Reference view's latest pass (0 without one).
fn reference_spp(world: &World) -> u32 {
    world
        .resource::<ReferenceView>()
        .reference
        .as_ref()
        .map_or(0, |r| r.spp)
}

/// Turns the first light (its maps rebuild, the view changes).
fn move_light(app: &mut App) {
    app.world_mut()
        .query::<&mut HairLight>()
        .iter_mut(app.world_mut())
        .next()
        .unwrap()
        .source = LightSource::Directional(Vec3::new(0.0, 0.8, 0.6));
}

/// On: the path tracer fills in the view pass by pass while frames go on; a real-time image handed in is compared
/// over the hair (itself: no error; 10 % brighter: +10 %); a light move cancels it and starts a new reference of
/// the new view; off: nothing is kept.
#[test]
fn reference_view_converges_compares_and_restarts_on_change() {
    let mut app = app_with_reference();
    update_until(&mut app, |w| reference_spp(w) == 8);
    let view = app.world().resource::<ReferenceView>();
    let (first, generation) = (view.reference.clone().unwrap(), view.generation);
    assert_eq!((first.image.width, first.image.height), (24, 16));
    let hair = first.coverage.iter().filter(|c| **c >= 0.5).count();
    assert!(hair > 20, "the groom is in view: {hair} hair pixels");
    for (scale, expected) in [(1.0, 0.0), (1.1, 0.1)] {
        let mut realtime = first.image.clone();
        realtime.pixels.iter_mut().for_each(|p| *p *= scale);
        let mut view = app.world_mut().resource_mut::<ReferenceView>();
        view.set_realtime(&realtime);
        let e = view.error.expect("an error once both images are in");
        assert!((e.bias - expected).abs() < 1e-4, "×{scale}: bias {}", e.bias);
    }
    move_light(&mut app);
    app.update();
    let view = app.world().resource::<ReferenceView>();
    assert!(view.generation > generation, "a new view");
    assert!(
        view.reference.is_none() && view.error.is_none(),
        "the old reference is dropped"
    );
    update_until(&mut app, |w| reference_spp(w) == 8);
    let second = app.world().resource::<ReferenceView>().reference.clone().unwrap();
    assert_ne!(
        first.image.pixels, second.image.pixels,
        "the new light is in the new reference"
    );
    app.world_mut().resource_mut::<ReferenceView>().enabled = false;
    app.update();
    let view = app.world().resource::<ReferenceView>();
    assert!(
        !view.rendering() && view.reference.is_none(),
        "off keeps nothing running"
    );
    assert_eq!(reference_spp(app.world()), 0);
}

/// Auto: a plan of the view lands off the frame and is applied (terms, layers, maps, table, strand detail);
/// orbiting at the same distance keeps it, a light move plans again (with the camera turned away from the hair:
/// nothing to measure, nothing dropped), and Auto turned off stops planning.
#[test]
fn auto_quality_plans_applies_and_replans_on_change() {
    let mut app = app_with_reference();
    app.world_mut().resource_mut::<ReferenceView>().enabled = false;
    app.add_plugins(AutoQualityPlugin);
    {
        let mut auto = app.world_mut().resource_mut::<AutoQuality>();
        (auto.enabled, auto.patch, auto.spp) = (true, (20, 12), 16);
    }
    let landed = |w: &World| w.resource::<AutoQuality>().plan.is_some();
    update_until_s(&mut app, 120, landed);
    let plan = app.world().resource::<AutoQuality>().plan.clone().unwrap();
    let q = plan.quality;
    assert_eq!(plan.choices.len(), 7, "{:?}", plan.choices);
    assert!(plan.error + plan.noise <= 0.05 + 1e-6, "{plan:?}");
    let world = app.world();
    assert_eq!(world.resource::<HairLook>().terms, q.terms);
    assert_eq!(world.resource::<HairLook>().dims.theta, q.theta_samples);
    let dom = world.resource::<DeepOpacitySettings>();
    assert_eq!((dom.layers, dom.resolution), (q.layers, q.resolution));
    assert_eq!(world.resource::<StrandDetail>().step, q.strand_step);
    let move_camera = |app: &mut App, t: Transform| {
        app.world_mut()
            .query_filtered::<&mut GlobalTransform, With<Progressive>>()
            .iter_mut(app.world_mut())
            .for_each(|mut g| *g = GlobalTransform::from(t));
    };
    // Half a turn about the hair at the same distance.
    let hair = {
        let b = app.world().resource::<HairBounds>();
        0.5 * (b.min + b.max)
    };
    let eye = hair + Vec3::new(0.0, 0.0, 0.25);
    move_camera(&mut app, Transform::from_translation(eye).looking_at(hair, Vec3::Y));
    app.update();
    assert!(landed(app.world()), "an orbit keeps the plan");
    move_camera(
        &mut app,
        Transform::from_translation(eye).looking_at(eye + Vec3::Z, Vec3::Y),
    );
    move_light(&mut app);
    app.update();
    let auto = app.world().resource::<AutoQuality>();
    assert!(
        auto.plan.is_none() && auto.progress().is_some(),
        "a light move plans again"
    );
    update_until_s(&mut app, 120, landed);
    let plan = app.world().resource::<AutoQuality>().plan.clone().unwrap();
    assert_eq!(plan.choices[0].decision, "everything kept", "{plan:?}");
    assert_eq!(app.world().resource::<StrandDetail>().step, 1);
    app.world_mut().resource_mut::<AutoQuality>().turn_off("manual");
    app.update();
    let auto = app.world().resource::<AutoQuality>();
    assert!(!auto.enabled && auto.progress().is_none(), "off stops planning");
}

/// The view's chart: each configuration, once converged and read back, is a point (its time to converge, its
/// block error against the latest reference), and so are the CPU methods' renders of the view; the current one is
/// named; a new view starts a new chart.
#[test]
fn view_chart_measures_each_configuration() {
    let mut app = app_with_reference();
    update_until(&mut app, |w| reference_spp(w) == 8);
    let reference = app.world().resource::<ReferenceView>().reference.clone().unwrap();
    for (terms, scale) in [(Terms::DUAL, 1.1), (Terms::SINGLE, 0.5)] {
        if app.world().resource::<HairLook>().terms != terms {
            app.world_mut().resource_mut::<HairLook>().terms = terms;
            update_until(&mut app, |w| {
                let mut q = w.try_query::<&Progressive>().unwrap();
                !q.iter(w).all(Progressive::converged)
            });
        }
        converge(&mut app);
        let mut realtime = reference.image.clone();
        realtime.pixels.iter_mut().for_each(|p| *p *= scale);
        app.world_mut().resource_mut::<ReferenceView>().set_realtime(&realtime);
        app.update();
    }
    // The CPU methods render the same view in the background and land as points too.
    update_until_s(&mut app, 120, |w| w.resource::<ViewChart>().cpu.len() == 2);
    app.update();
    let world = app.world();
    let (chart, view) = (world.resource::<ViewChart>(), world.resource::<ReferenceView>());
    let points = chart.points(view);
    assert_eq!(chart.points, points, "the panel's points are the latest reference's");
    assert_eq!(
        points.len(),
        4,
        "{:?}",
        points.iter().map(|p| &p.method).collect::<Vec<_>>()
    );
    let cpu: Vec<_> = points[2..].iter().map(|p| p.method.as_str()).collect();
    assert_eq!(cpu, ["CPU single · 16 spp", "CPU dual · 16 spp"]);
    assert!(
        points[2..]
            .iter()
            .all(|p| p.seconds > 0.0 && p.rel_rmse.is_finite() && p.rel_rmse > 0.0),
        "{points:?}"
    );
    assert_ne!(
        chart.cpu[0].image.pixels, chart.cpu[1].image.pixels,
        "dual is not single"
    );
    assert!(chart.current.starts_with("single") && points[1].method == chart.current);
    // Block errors of scaled copies: |scale − 1| × rms/mean of the reference's block sums (≥ |scale − 1|).
    assert!(points.iter().all(|p| p.seconds > 0.0), "{points:?}");
    assert!(points[0].rel_rmse >= 0.1 - 1e-4, "{points:?}");
    assert!(
        (points[1].rel_rmse / points[0].rel_rmse - 5.0).abs() < 1e-3,
        "{points:?}"
    );
    move_light(&mut app);
    app.update();
    let chart = app.world().resource::<ViewChart>();
    assert!(
        chart.measured.is_empty() && chart.cpu.is_empty(),
        "a new view, a new chart"
    );
}
