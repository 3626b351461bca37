//! GPU vs CPU twin: the hair material on a real adapter (lavapipe in CI) against its Rust twins, stage by
//! stage on hair pixels. Debug renders output each pixel's world position and tangent (the rasteriser's
//! interpolants) and its shading inputs (θ_i, θ_o, φ, n). From the position and tangent alone the CPU recomputes
//! the angles (`FiberAngles::from_world`, twin of `fiber_angles`) and n (`LightMaps`: pass 1's nearest depth,
//! pass 2's segment walk and the layered lookup), then shades them (`dual::shade`) and compares the radiance
//! under every combination of the material's term switches.

use std::sync::{Arc, Mutex};

use bevy::prelude::*;
use bevy::render::gpu_readback::{Readback, ReadbackComplete};
use hair_lookdev::dual::neighbours::{ConeMarch, shade_in_medium};
use hair_lookdev::dual::shading::BackscatterNorm;
use hair_lookdev::dual::{ShadowPath, TableDims, Terms, bake_tables};
use hair_lookdev::fiber::frame::FiberAngles;
use hair_lookdev::fiber::{ChiangLobes, FiberModel, FiberParams};
use hair_lookdev::head::{HeadMesh, HeadShape, HeadSphere, skin_radiance};
use hair_lookdev::reference::{Camera as ReferenceCamera, light_sample};
use hair_lookdev::render::deep_opacity::{DeepOpacityMaps, DeepOpacitySettings};
use hair_lookdev::render::dom_twin::LightMaps;
use hair_lookdev::render::headless::{Capture, RenderError, RenderRequest, headless_app, render, settle};
use hair_lookdev::render::lights::{HairLight, LightSource};
use hair_lookdev::render::luts::HairLook;
use hair_lookdev::render::material::{DebugView, MaterialOutput};
use hair_lookdev::scene::CameraDesc;
use hair_lookdev::strands::groom::{GroomRecipe, Scalp};

mod common;
use common::have_adapter;

/// Chiang's fibre at its default lobes.
fn chiang() -> FiberParams {
    FiberParams {
        model: FiberModel::Chiang(ChiangLobes::default()),
        ..FiberParams::default()
    }
}

/// The directional light of the twin scene; [`point_light`] is its point-light variant.
fn directional_light() -> HairLight {
    HairLight {
        source: LightSource::Directional(Vec3::new(1.0, 0.4, 0.6).normalize()),
        power: Vec3::new(3.0, 2.8, 2.6),
        deep_opacity: true,
    }
}

/// A point light near the groom (perspective maps, falloff over the hair's depth).
fn point_light() -> HairLight {
    HairLight {
        source: LightSource::Point(Vec3::new(0.35, 0.15, 0.25)),
        power: Vec3::new(0.6, 0.55, 0.5),
        deep_opacity: true,
    }
}

fn request(fiber: FiberParams, terms: Terms, output: MaterialOutput) -> RenderRequest {
    request_lit(fiber, terms, output, directional_light())
}

fn request_lit(fiber: FiberParams, terms: Terms, output: MaterialOutput, light: HairLight) -> RenderRequest {
    // Thick, dense strands so that the deep opacity maps count several fibres in front of most pixels.
    let recipe = GroomRecipe {
        strands: 4000,
        points_per_strand: 16,
        radius: 4e-4,
        seed: 3,
        ..GroomRecipe::default()
    };
    RenderRequest {
        strands: recipe.generate().unwrap(),
        look: HairLook {
            fiber,
            terms,
            dims: TableDims::default(),
        },
        lights: vec![light],
        camera: CameraDesc {
            position: Vec3::new(0.0, -0.05, -0.7),
            target: Vec3::new(0.0, -0.05, 0.0),
            up: Vec3::Y,
            fov_y_deg: 40.0,
            resolution: (128, 96),
        },
        background: Vec3::ZERO,
        deep_opacity: DeepOpacitySettings {
            resolution: 256,
            ..DeepOpacitySettings::default()
        },
        output,
        head: None,
        // One sample at the pixel centres: the twin compares each pixel's own shading inputs.
        samples: 1,
    }
}

/// What the CPU twins compute for one hair pixel from the GPU's interpolants, beside what the GPU computed.
struct TwinPixel {
    /// Index into the image.
    index: usize,
    /// The GPU's (θ_i, θ_o, φ) and n.
    gpu: (FiberAngles, f32),
    /// The CPU's from the pixel's position, tangent and fibre width: the angles and the maps' shadow path.
    cpu: (FiberAngles, ShadowPath),
    /// The GPU's interpolants: world position, tangent, true fibre width.
    fibre: (Vec3, Vec3, f32),
}

/// Each of the request's lights' deep opacity maps, built on the CPU as the GPU builds them.
fn light_maps(req: &RenderRequest) -> Vec<LightMaps> {
    req.lights
        .iter()
        .map(|l| LightMaps::build(&req.strands, l.source, &req.deep_opacity).with_head(req.head.as_ref()))
        .collect()
}

/// The hair pixels of one request, with each stage recomputed on the CPU (`maps`: [`light_maps`]).
fn twin_pixels(req: &RenderRequest, maps: &[LightMaps]) -> Vec<TwinPixel> {
    // The rounded value plus the remainder the half-float target dropped: the f32 the shader computed.
    let debug = |view| {
        let part = |remainder| {
            let output = MaterialOutput::Debug { view, remainder };
            render(RenderRequest { output, ..req.clone() }).expect("debug render")
        };
        let (mut value, remainder) = (part(false), part(true));
        for (v, r) in value.pixels.iter_mut().zip(&remainder.pixels) {
            *v = std::array::from_fn(|c| v[c] + r[c]);
        }
        value
    };
    let (inputs, positions, tangents) = (
        debug(DebugView::ShadingInputs),
        debug(DebugView::PositionCount),
        debug(DebugView::Tangent),
    );
    let (light, maps) = (&req.lights[0], &maps[0]);
    let xyz = |p: &[f32; 4]| Vec3::new(p[0], p[1], p[2]);
    inputs
        .pixels
        .iter()
        .zip(&positions.pixels)
        .zip(&tangents.pixels)
        .enumerate()
        // The background stays 0 and the head writes alpha 1; a fibre's width is far below both.
        .filter(|(_, (_, t))| t[3] > 0.0 && t[3] < HEAD_ALPHA)
        .map(|(index, ((i, p), t))| {
            let world = xyz(p);
            let wo = req.camera.position - world;
            TwinPixel {
                index,
                gpu: (
                    FiberAngles {
                        theta_i: i[0],
                        theta_o: i[1],
                        phi: i[2],
                    },
                    i[3],
                ),
                cpu: (
                    FiberAngles::from_world(xyz(t), light.source.towards(world), wo),
                    maps.shadow_path(world, t[3]),
                ),
                fibre: (world, xyz(t), t[3]),
            }
        })
        .collect()
}

/// Largest angle difference between the GPU's and the CPU's shading angles (φ compared around the circle), radians.
fn worst_angle_error(pixels: &[TwinPixel]) -> f32 {
    let wrap = |d: f32| (d + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
    pixels
        .iter()
        .map(|p| {
            let (g, c) = (p.gpu.0, p.cpu.0);
            (g.theta_i - c.theta_i)
                .abs()
                .max((g.theta_o - c.theta_o).abs())
                .max(wrap(g.phi - c.phi).abs())
        })
        .fold(0.0, f32::max)
}

/// The expected crossings of a maps' shadow path.
fn count(path: ShadowPath) -> f32 {
    match path {
        ShadowPath::Count { n, .. } => n,
        other => panic!("the maps gave {other:?}"),
    }
}

/// Mean |n_GPU − n_CPU| over mean n, the share of pixels whose n differs by more than 0.05 fibres, and the
/// largest n.
fn count_error(pixels: &[TwinPixel]) -> (f32, f32, f32) {
    let (mut diff, mut sum, mut off, mut max_n) = (0.0f64, 0.0f64, 0, 0.0f32);
    for p in pixels {
        let d = (p.gpu.1 - count(p.cpu.1)).abs();
        diff += d as f64;
        sum += p.gpu.1 as f64;
        off += usize::from(d > 0.05);
        max_n = max_n.max(p.gpu.1);
    }
    (
        (diff / sum.max(1e-30)) as f32,
        off as f32 / pixels.len().max(1) as f32,
        max_n,
    )
}

/// Mean relative error of the GPU radiance against the CPU shading, summed over the request's lights, of each
/// pixel's interpolants (angles from `FiberAngles::from_world`, n from each light's `maps`, the light arriving
/// as the CPU renderers take it, `reference::light_sample`).
fn radiance_error(
    fiber: &FiberParams,
    terms: Terms,
    req: &RenderRequest,
    maps: &[LightMaps],
    pixels: &[TwinPixel],
    radiance: &Capture,
) -> f32 {
    let tables = bake_tables(fiber, TableDims::default());
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for p in pixels {
        let (world, tangent, width) = p.fibre;
        let cpu: Vec3 = req
            .lights
            .iter()
            .zip(maps)
            .filter_map(|(light, maps)| {
                let (wi, _, irradiance) = light_sample(&light.to_scene(), world);
                if maps.head_blocks(world) {
                    return None;
                }
                let wo = (req.camera.position - world).normalize();
                let a = FiberAngles::from_world(tangent, wi, wo);
                let path = maps.shadow_path(world, width);
                let march = ConeMarch {
                    first: width,
                    last: maps.span(),
                };
                let norm = BackscatterNorm::Derived;
                let behind = maps.hair_behind(world, width);
                let at = (world, tangent, wo);
                let f = shade_in_medium(&tables, at, wi, path, march, maps, terms, norm, behind);
                Some(f.total() * a.theta_i.cos() * irradiance)
            })
            .sum();
        let r = radiance.pixels[p.index];
        num += (Vec3::new(r[0], r[1], r[2]) - cpu).abs().element_sum() as f64;
        den += cpu.element_sum() as f64;
    }
    (num / den.max(1e-30)) as f32
}

/// Every combination of the three term switches (each a shader def of the material) on a Chiang fibre, and the
/// default Marschner fibre with all terms. The angles and n do not depend on the terms, so one set of debug
/// renders per fibre serves all its combinations.
#[test]
fn gpu_shading_matches_the_cpu_twin() {
    if !have_adapter("gpu_shading_matches_the_cpu_twin") {
        return;
    }
    let switches = |k: u32| Terms {
        local_backscatter: k & 1 != 0,
        global_forward: k & 2 != 0,
        all_orders: k & 4 != 0,
        cone_forward: true,
    };
    let chiang_combos = (0..8).map(switches).chain([Terms::STRAIGHT]).collect::<Vec<_>>();
    for (fiber, combos, light) in [
        (chiang(), chiang_combos, directional_light()),
        (FiberParams::default(), vec![Terms::DUAL], directional_light()),
        (chiang(), vec![Terms::DUAL], point_light()),
    ] {
        let lit = |terms| request_lit(fiber.clone(), terms, MaterialOutput::Radiance, light.clone());
        let req = lit(Terms::DUAL);
        let maps = light_maps(&req);
        let pixels = twin_pixels(&req, &maps);
        assert!(
            pixels.len() > 500,
            "the hair must cover the image: {} pixels",
            pixels.len()
        );
        let angle = worst_angle_error(&pixels);
        let (n_err, n_off, max_n) = count_error(&pixels);
        let kind = match light.source {
            LightSource::Directional(_) => "directional",
            LightSource::Point(_) => "point",
        };
        eprintln!(
            "{:?}, {kind} light: {} hair pixels, worst angle error {angle:.2e} rad, n: mean error {n_err:.5}, \
             {:.3} % of pixels off by > 0.05, max n {max_n:.1}",
            fiber.model,
            pixels.len(),
            100.0 * n_off
        );
        assert!(max_n > 1.0, "deep opacity maps must shadow some pixels: max n {max_n}");
        // Measured: angles 3.9e-4 rad at worst (lavapipe's asin); n 0.001 % mean and 0.04 % of pixels off
        // (directional), 0.005 % and 0.17 % (point): texels on ribbon edges, rasterised on either side.
        assert!(angle < 1e-3, "fiber_angles vs FiberAngles::from_world: {angle} rad");
        assert!(
            n_err < 0.001 && n_off < 0.01,
            "{kind} light: deep-opacity n vs LightMaps: mean {n_err}, off {n_off}"
        );
        for terms in combos {
            let radiance = render(lit(terms)).expect("radiance render");
            let err = radiance_error(&fiber, terms, &req, &maps, &pixels, &radiance);
            eprintln!(
                "{:?}, {kind} light, {terms:?}: mean relative error {err:.5}",
                fiber.model
            );
            // Measured 0.05–0.07 % for every combination (the camera target holds radiance at half precision).
            assert!(
                err < 0.0025,
                "{kind} light, {terms:?}: GPU vs CPU mean relative error {err}"
            );
            if terms == Terms::DUAL {
                // The cone's light is part of what was compared: without it the CPU is far off.
                let straight = radiance_error(&fiber, Terms::STRAIGHT, &req, &maps, &pixels, &radiance);
                eprintln!("{kind} light: against the straight-ray CPU shading {straight:.4}");
                assert!(straight > 0.02, "{kind} light: the cone adds light: {straight}");
            }
        }
    }
}

/// Three lights at once, one in each of the material's map slots (two directional, one point): the radiance
/// is the sum of each light's CPU twin, so a slot bound to another light's maps, or left out, fails it.
#[test]
fn three_lights_shade_with_their_own_maps() {
    if !have_adapter("three_lights_shade_with_their_own_maps") {
        return;
    }
    let fiber = chiang();
    let rim = HairLight {
        source: LightSource::Directional(Vec3::new(-0.3, 0.5, 1.0).normalize()),
        power: Vec3::new(1.0, 1.2, 1.5),
        deep_opacity: true,
    };
    let req = RenderRequest {
        lights: vec![directional_light(), rim, point_light()],
        ..request(fiber.clone(), Terms::DUAL, MaterialOutput::Radiance)
    };
    let maps = light_maps(&req);
    let pixels = twin_pixels(&req, &maps);
    let radiance = render(req.clone()).expect("radiance render");
    let err = radiance_error(&fiber, Terms::DUAL, &req, &maps, &pixels, &radiance);
    let first_two = RenderRequest {
        lights: req.lights[..2].to_vec(),
        ..req.clone()
    };
    let alone = radiance_error(&fiber, Terms::DUAL, &first_two, &maps, &pixels, &radiance);
    eprintln!("three lights: mean relative error {err:.5} (against the first two alone: {alone:.3})");
    assert!(err < 0.0025, "three lights: GPU vs CPU mean relative error {err}");
    assert!(alone > 0.02, "the third light must add light: {alone}");
}

/// Σ |a − b| / Σ b over every pixel and channel, and (Σ a − Σ b) / Σ b: per-pixel and mean difference.
fn image_difference(a: &Capture, b: &Capture) -> (f32, f32) {
    let (mut diff, mut sum_a, mut sum_b) = (0.0f64, 0.0f64, 0.0f64);
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            diff += f64::from((p[c] - q[c]).abs());
            sum_a += f64::from(p[c]);
            sum_b += f64::from(q[c]);
        }
    }
    ((diff / sum_b) as f32, ((sum_a - sum_b) / sum_b) as f32)
}

/// One cone deflection a sample (a camera averaging 64 samples, `Progressive::interleaves_cone`) converges to
/// every deflection in every sample: against 63 such samples (the same sub-pixel offsets but the last) its mean
/// differs by under 0.5 %, and its pixels less than 8 such samples' do, which march as much as it does (8 deflections
/// each).
#[test]
fn interleaved_cone_converges_to_every_deflection_a_sample() {
    if !have_adapter("interleaved_cone_converges_to_every_deflection_a_sample") {
        return;
    }
    let go = |terms, samples| {
        let req = RenderRequest {
            samples,
            ..request(chiang(), terms, MaterialOutput::Radiance)
        };
        render(req).expect("radiance render")
    };
    let (interleaved, every) = (go(Terms::DUAL, 64), go(Terms::DUAL, 63));
    let (pixels, mean) = image_difference(&interleaved, &every);
    let (same_march, _) = image_difference(&go(Terms::DUAL, 8), &every);
    let (cone, _) = image_difference(&every, &go(Terms::STRAIGHT, 63));
    eprintln!(
        "interleaved vs every deflection: pixels {pixels:.4}, mean {mean:+.4}; 8 samples of every deflection: \
         {same_march:.4}; the cone's share: {cone:.4}"
    );
    assert!(mean.abs() < 0.005, "mean {mean}");
    assert!(pixels < same_march, "pixels {pixels} against 8 samples' {same_march}");
    assert!(
        cone > 3.0 * pixels,
        "the cone's light is what is compared: {cone} vs {pixels}"
    );
}

/// Tangent-view alpha above which a pixel is the head's: its skin material writes 1, and a fibre's width (which
/// the hair writes there, in metres) is far below.
const HEAD_ALPHA: f32 = 0.5;

/// The head, seen from the front-right and lit from the left and behind (and from the front): hair in its shadow
/// gets none of the first light, the rest matches the CPU twin, and the skin is the Lambert twin
/// (`head::skin_radiance`). Once as the sphere (tested analytically) and once as that sphere tessellated into a
/// mesh (drawn into the maps' pass 1, and shadowing through them: the twin is `LightMaps::with_head`).
#[test]
fn the_head_shadows_the_hair_and_is_lit_as_its_twin() {
    if !have_adapter("the_head_shadows_the_hair_and_is_lit_as_its_twin") {
        return;
    }
    let fiber = chiang();
    let sphere = HeadSphere::in_scalp(Vec3::ZERO, 0.1);
    let mesh = HeadMesh::new(&[sphere.tessellated(24, 48)]).unwrap();
    let base = request(fiber.clone(), Terms::DUAL, MaterialOutput::Radiance);
    // A cap of 50° around the crown leaves the face and the sides of the head bare.
    let recipe = GroomRecipe {
        strands: 3000,
        points_per_strand: 16,
        radius: 4e-4,
        seed: 3,
        scalp: Scalp {
            cap_angle_deg: 50.0,
            ..Scalp::default()
        },
        ..GroomRecipe::default()
    };
    let mut shadowed_pixels = Vec::new();
    for head in [HeadShape::Sphere(sphere), HeadShape::Mesh(Arc::new(mesh))] {
        let req = RenderRequest {
            strands: recipe.generate().unwrap(),
            head: Some(head.clone()),
            lights: vec![
                HairLight {
                    source: LightSource::Directional(Vec3::new(-0.9, 0.2, -0.4).normalize()),
                    ..directional_light()
                },
                HairLight {
                    source: LightSource::Directional(Vec3::new(0.5, 0.3, 0.8).normalize()),
                    ..directional_light()
                },
            ],
            camera: CameraDesc {
                position: Vec3::new(0.25, 0.0, 0.65),
                target: Vec3::new(0.0, -0.05, 0.0),
                ..base.camera.clone()
            },
            ..base.clone()
        };
        let maps = light_maps(&req);
        let pixels = twin_pixels(&req, &maps);
        let shadowed: Vec<usize> = (pixels.iter())
            .filter(|p| maps[0].head_blocks(p.fibre.0))
            .map(|p| p.index)
            .collect();
        let radiance = render(req.clone()).expect("radiance render");
        let err = radiance_error(&fiber, Terms::DUAL, &req, &maps, &pixels, &radiance);
        // Skin: the pixels the head drew, against the Lambert twin where the pixel centre's ray meets the head.
        let tangents = render(RenderRequest {
            output: MaterialOutput::Debug {
                view: DebugView::Tangent,
                remainder: false,
            },
            ..req.clone()
        })
        .expect("tangent render");
        let camera = ReferenceCamera::new(&req.camera);
        let lights: Vec<_> = req.lights.iter().map(HairLight::to_scene).collect();
        let width = req.camera.resolution.0 as usize;
        let (mut skin, mut num, mut den) = (0, 0.0f64, 0.0f64);
        for (i, t) in tangents.pixels.iter().enumerate() {
            let ray = camera.ray((i % width) as f32 + 0.5, (i / width) as f32 + 0.5);
            let Some(at) = head.hit(ray.origin, ray.dir).filter(|_| t[3] > HEAD_ALPHA) else {
                continue;
            };
            let cpu = skin_radiance(ray.origin + at.t * ray.dir, at.normal, &lights);
            let r = radiance.pixels[i];
            num += (Vec3::new(r[0], r[1], r[2]) - cpu).abs().element_sum() as f64;
            den += cpu.element_sum() as f64;
            skin += 1;
        }
        let skin_err = num / den.max(1e-30);
        let kind = if matches!(head, HeadShape::Sphere(_)) {
            "sphere"
        } else {
            "mesh"
        };
        eprintln!(
            "{kind} head: {} hair pixels ({} in its shadow), mean relative error {err:.5}; {skin} skin pixels, {skin_err:.5}",
            pixels.len(),
            shadowed.len()
        );
        assert!(
            shadowed.len() > 100 && shadowed.len() + 100 < pixels.len(),
            "{kind}: {} of {} shadowed",
            shadowed.len(),
            pixels.len()
        );
        assert!(
            err < 0.0025,
            "{kind}: hair beside the head: GPU vs CPU mean relative error {err}"
        );
        // Measured 0.8 % over 86 pixels (the fringe hides most of the face) for the sphere: it is drawn as 32 × 64
        // facets, whose points lie inside the true sphere, which the cosine feels most at the silhouette.
        assert!(
            skin > 50 && skin_err < 0.02,
            "{kind}: skin: {skin} pixels, mean relative error {skin_err}"
        );
        shadowed_pixels.push(shadowed);
    }
    // The mesh's shadow in the maps is the sphere's, up to its facets and the maps' texels.
    let (exact, mapped) = (&shadowed_pixels[0], &shadowed_pixels[1]);
    let both = exact.iter().filter(|i| mapped.contains(i)).count();
    eprintln!("shadowed: sphere {}, mesh {}, both {both}", exact.len(), mapped.len());
    assert!(
        both as f32 > 0.95 * exact.len().max(mapped.len()) as f32,
        "the mesh shadows {} pixels and the sphere {}, {both} in common",
        mapped.len(),
        exact.len()
    );
}

/// Light 0's deep-opacity counts buffer as the GPU holds it now (read back over the next frames).
fn read_counts(app: &mut App) -> Vec<u8> {
    let world = app.world_mut();
    let counts = world
        .query::<&DeepOpacityMaps>()
        .iter(world)
        .find(|m| m.slot == 0)
        .map(|m| m.counts.clone())
        .expect("light 0 has maps");
    let data = Arc::new(Mutex::new(None));
    let sink = data.clone();
    let reader = world
        .spawn(Readback::buffer(counts))
        .observe(move |done: On<ReadbackComplete>| *sink.lock().unwrap() = Some(done.data.clone()))
        .id();
    for _ in 0..100 {
        app.update();
        if data.lock().unwrap().is_some() {
            break;
        }
    }
    app.world_mut().despawn(reader);
    data.lock().unwrap().take().expect("the counts buffer was read back")
}

/// Switches light 0's pass-1 camera (and pass 2 in its view) on or off, and clears its pending frames.
fn light_camera(app: &mut App, on: bool) {
    let world = app.world_mut();
    let mut maps = world.query::<&mut DeepOpacityMaps>();
    let mut m = maps.iter_mut(world).find(|m| m.slot == 0).expect("light 0 has maps");
    m.frames_left = 0;
    let camera = m.camera;
    world.get_mut::<Camera>(camera).expect("the light's camera").is_active = on;
}

/// With warm pipelines, one frame of the light's camera draws the whole maps: after the light moves, the
/// maps of the rebuild's first frame equal those a second frame over the same light draws (`SETTLE_FRAMES`).
#[test]
fn one_frame_draws_the_deep_opacity_maps() {
    if !have_adapter("one_frame_draws_the_deep_opacity_maps") {
        return;
    }
    let mut app = headless_app(
        request(FiberParams::default(), Terms::DUAL, MaterialOutput::Radiance),
        Arc::new(Mutex::new(None)),
    );
    app.finish();
    app.cleanup();
    settle(&mut app).expect("the headless app settles");
    let before = read_counts(&mut app);
    let world = app.world_mut();
    for mut light in world.query::<&mut HairLight>().iter_mut(world) {
        light.source = LightSource::Directional(Vec3::new(-0.6, 0.5, 0.6).normalize());
    }
    app.update();
    light_camera(&mut app, false);
    let one = read_counts(&mut app);
    light_camera(&mut app, true);
    app.update();
    light_camera(&mut app, false);
    let two = read_counts(&mut app);
    let words = |b: &[u8]| b.chunks_exact(4).filter(|w| w != &[0; 4]).count();
    assert!(
        words(&one) > 1000,
        "the rebuild drew the maps: {} non-zero words",
        words(&one)
    );
    assert_ne!(one, before, "the light moved, so the maps changed");
    assert!(
        one == two,
        "a second frame changed {} of {} words",
        one.iter().zip(&two).filter(|(a, b)| a != b).count(),
        one.len()
    );
}

/// Maps whose counts buffer would not fit one storage binding are refused before anything is drawn.
#[test]
fn maps_too_large_for_the_gpu_are_refused() {
    let mut req = request(FiberParams::default(), Terms::DUAL, MaterialOutput::Radiance);
    req.deep_opacity.resolution = 2048;
    let err = render(req).expect_err("2048² maps do not fit");
    assert!(matches!(err, RenderError::MapResolution(2048)), "{err}");
    assert!(err.to_string().contains("2048"), "{err}");
}
