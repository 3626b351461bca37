//! GPU vs CPU twin: the hair material on a real adapter (lavapipe in CI) against `dual::shade` on the same
//! inputs. One render outputs the shading inputs per pixel (θ_i, θ_o, φ, n from the deep opacity maps), one
//! the radiance; the CPU shades the inputs and the two must agree on hair pixels. The deep-opacity lookup and
//! the compute accumulation are not twinned per pixel here (n comes from the GPU); their Rust twins
//! (`layered_count`, `segment_samples`) have unit tests of their own.

use glam::Vec3;
use hair_lookdev::dual::{ShadowPath, TableDims, Terms, bake_tables, shade};
use hair_lookdev::fiber::frame::FiberAngles;
use hair_lookdev::fiber::{ChiangLobes, FiberModel, FiberParams};
use hair_lookdev::render::deep_opacity::{DeepOpacitySettings, HairLight};
use hair_lookdev::render::headless::{Capture, RenderRequest, render};
use hair_lookdev::render::luts::HairLook;
use hair_lookdev::scene::CameraDesc;
use hair_lookdev::strands::groom::GroomRecipe;

/// True when a Vulkan driver is installed; otherwise the test skips loudly, or fails under CI's
/// `HAIR_LOOKDEV_REQUIRE_GPU=1`.
fn have_adapter(test: &str) -> bool {
    let icds = ["/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d"]
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .count();
    if icds > 0 {
        return true;
    }
    assert!(
        std::env::var("HAIR_LOOKDEV_REQUIRE_GPU").is_err(),
        "{test}: no Vulkan driver, and HAIR_LOOKDEV_REQUIRE_GPU is set"
    );
    eprintln!("\n!!!!! SKIPPED {test}: no Vulkan driver installed (apt-get install mesa-vulkan-drivers) !!!!!\n");
    false
}

fn request(fiber: FiberParams, terms: Terms, debug_inputs: bool) -> RenderRequest {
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
        lights: vec![HairLight {
            direction: Vec3::new(1.0, 0.4, 0.6).normalize(),
            irradiance: Vec3::new(3.0, 2.8, 2.6),
            deep_opacity: true,
        }],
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
        debug_inputs,
        head: None,
    }
}

/// Mean relative error of the GPU radiance against the CPU twin on hair pixels, and the hair-pixel count.
fn compare(
    fiber: &FiberParams,
    terms: Terms,
    inputs: &Capture,
    radiance: &Capture,
    light: &HairLight,
) -> (f32, usize, f32) {
    let tables = bake_tables(fiber, TableDims::default());
    let (mut num, mut den, mut hair, mut max_n) = (0.0f64, 0.0f64, 0, 0.0f32);
    for (i, r) in inputs.pixels.iter().zip(&radiance.pixels) {
        if i == &[0.0; 4] {
            continue; // background (no hair)
        }
        hair += 1;
        max_n = max_n.max(i[3]);
        let a = FiberAngles {
            theta_i: i[0],
            theta_o: i[1],
            phi: i[2],
        };
        let cpu = shade(&tables, a, ShadowPath::Count { n: i[3] }, terms) * a.theta_i.cos() * light.irradiance;
        let gpu = Vec3::new(r[0], r[1], r[2]);
        num += (gpu - cpu).abs().element_sum() as f64;
        den += cpu.element_sum() as f64;
    }
    ((num / den.max(1e-30)) as f32, hair, max_n)
}

/// Every combination of the three term switches (each a shader def of the material) on a Chiang fibre, and the
/// default Marschner fibre with all terms. The inputs (θ_i, θ_o, φ, n) do not depend on the terms, so one debug
/// render per fibre serves all its combinations.
#[test]
fn gpu_shading_matches_the_cpu_twin() {
    if !have_adapter("gpu_shading_matches_the_cpu_twin") {
        return;
    }
    let switches = |k: u32| Terms {
        local_backscatter: k & 1 != 0,
        global_forward: k & 2 != 0,
        all_orders: k & 4 != 0,
    };
    let chiang = FiberParams {
        model: FiberModel::Chiang(ChiangLobes::default()),
        ..FiberParams::default()
    };
    for (fiber, combos) in [
        (chiang, (0..8).map(switches).collect::<Vec<_>>()),
        (FiberParams::default(), vec![Terms::DUAL]),
    ] {
        let inputs = render(request(fiber.clone(), Terms::DUAL, true)).expect("debug render");
        for terms in combos {
            let radiance = render(request(fiber.clone(), terms, false)).expect("radiance render");
            let light = request(fiber.clone(), terms, false).lights[0].clone();
            let (err, hair, max_n) = compare(&fiber, terms, &inputs, &radiance, &light);
            eprintln!(
                "{:?} {terms:?}: {hair} hair pixels, max n {max_n:.1}, mean relative error {err:.5}",
                fiber.model
            );
            assert!(hair > 500, "the hair must cover the image: {hair} pixels");
            assert!(max_n > 1.0, "deep opacity maps must shadow some pixels: max n {max_n}");
            // Measured 0.14–0.16 % for every combination.
            assert!(err < 0.005, "{terms:?}: GPU vs CPU mean relative error {err}");
        }
    }
}
