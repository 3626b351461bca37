//! `stability`'s temporal sweeps: the canonical groom with its lights orbiting it (`light-orbit`, about the
//! vertical axis, from the camera's side to the side) or the camera orbiting it (`camera-orbit`), in steps of
//! `--temporal-step` degrees over [`ORBIT_DEG`]. Every frame is path traced with one fixed seed (so that the
//! change from frame to frame is the scene's, not the noise's) and drawn by the real-time renderer, converged,
//! in one session that only moves the light or the camera, as an artist dragging it would. Writes
//! `temporal.csv` (orbit, angle, both frames' mean hair radiance) and returns each orbit's [`Steps`].

use std::fmt::Write as _;
use std::path::Path;

use glam::Quat;

use super::reference::{Method, ReferenceArgs, ReferenceCliError, integrator};
use super::suite::scene_at_width;
use crate::linear_image::Image;
use crate::reference::{Camera, ReferenceScene, render};
use crate::render::headless::RenderRequest;
use crate::render::lights::HairLight;
use crate::render::session::Session;
use crate::scene::Light;

/// How far each orbit turns, degrees.
pub const ORBIT_DEG: f32 = 90.0;
/// The path tracer's seed, the same for every frame.
const SEED: u64 = 0x7e39;

/// What moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Orbit {
    /// The light turns about the vertical axis.
    Light,
    /// The camera turns about the vertical axis through its target.
    Camera,
}

impl Orbit {
    /// Both orbits.
    pub const ALL: [Orbit; 2] = [Orbit::Light, Orbit::Camera];

    /// The sweep's name (`--sweeps`).
    pub fn name(self) -> &'static str {
        match self {
            Orbit::Light => "light-orbit",
            Orbit::Camera => "camera-orbit",
        }
    }
}

/// One frame of an orbit: the mean hair radiance of both renderers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Turn from the start, degrees.
    pub angle_deg: f32,
    /// Path tracer.
    pub path: f64,
    /// Real-time renderer, converged.
    pub realtime: f64,
}

/// How an orbit's frames change from one to the next. A step is Δ_k = (m_{k+1} − m_k) / m̄, the change of
/// mean hair radiance relative to the orbit's mean. The reference's own step at k is the mean |Δ^path| over
/// the steps within [`STEP_WINDOW`] of it (the path tracer's frames carry some noise even with one seed, and a
/// single step of it can stand still), floored at the median |Δ^path|; the ratio at a step is |Δ^rt_k| over
/// that. A pop (a layer boundary, a table cell, coverage) is a real-time step well above its neighbours'.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Steps {
    /// The path tracer's largest |Δ|.
    pub path_worst: f64,
    /// The real-time renderer's largest |Δ|.
    pub realtime_worst: f64,
    /// The largest ratio.
    pub worst_ratio: f64,
    /// The angle the worst step starts from, degrees.
    pub at_deg: f32,
}

/// Steps on either side of a step that make up the reference's own step there.
pub const STEP_WINDOW: usize = 2;

/// The steps of an orbit (None with fewer than two frames).
pub fn steps(frames: &[Frame]) -> Option<Steps> {
    let relative = |m: fn(&Frame) -> f64| -> Vec<f64> {
        let mean = frames.iter().map(m).sum::<f64>() / frames.len() as f64;
        frames
            .windows(2)
            .map(|w| ((m(&w[1]) - m(&w[0])) / mean).abs())
            .collect()
    };
    let (path, realtime) = (relative(|f| f.path), relative(|f| f.realtime));
    let mut sorted = path.clone();
    sorted.sort_by(f64::total_cmp);
    let floor = *sorted.get(sorted.len() / 2)?;
    let own = |k: usize| {
        let near = &path[k.saturating_sub(STEP_WINDOW)..(k + STEP_WINDOW + 1).min(path.len())];
        (near.iter().sum::<f64>() / near.len() as f64).max(floor).max(1e-12)
    };
    let worst = |d: &[f64]| d.iter().fold(0.0f64, |w, &d| w.max(d));
    let (k, worst_ratio) = realtime
        .iter()
        .enumerate()
        .map(|(k, r)| (k, r / own(k)))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    Some(Steps {
        path_worst: worst(&path),
        realtime_worst: worst(&realtime),
        worst_ratio,
        at_deg: frames[k].angle_deg,
    })
}

/// Mean hair radiance: the image's summed RGB mean over the hair's area (the path tracer's coverage), on a
/// black background.
pub fn hair_mean(image: &Image, coverage: &[f32]) -> f64 {
    let area: f64 = coverage.iter().map(|&c| c as f64).sum();
    let total: f64 = image.pixels.iter().map(|p| (p.x + p.y + p.z) as f64 / 3.0).sum();
    total / area.max(1e-12)
}

/// Renders one orbit of the scene at `path` at `width` pixels across, `spp` path samples and
/// the real-time renderer's default samples, reporting each frame on stderr.
pub fn orbit_frames(
    orbit: Orbit,
    path: &Path,
    width: u32,
    step_deg: f32,
    spp: u32,
) -> Result<Vec<Frame>, ReferenceCliError> {
    let mut desc = scene_at_width(path, Some(width))?;
    let strands = desc.strands(path)?;
    let fiber = desc.fiber_params(path)?;
    let head = desc.head_shape(path)?;
    let mut traced = ReferenceScene::new(&desc, &strands, fiber.clone()).with_head(head.clone());
    let failed = |source| ReferenceCliError::Realtime {
        path: path.to_owned(),
        source: Box::new(source),
    };
    let request = RenderRequest {
        head,
        ..RenderRequest::new(&desc, strands, fiber)
    };
    let mut session = Session::new(request).map_err(failed)?;
    let (start_lights, start_eye) = (desc.lights.clone(), desc.camera.position);
    let path_args = ReferenceArgs::lit_by_scene(path, path.with_extension("exr"), Method::Path, spp, SEED, false);
    let tracer = integrator(&path_args, &traced)?; // the fibre's alone: the same for every frame
    let count = (ORBIT_DEG / step_deg.max(1e-3)).round() as usize;
    let mut frames = Vec::with_capacity(count + 1);
    for k in 0..=count {
        let angle_deg = k as f32 * step_deg;
        let turn = Quat::from_rotation_y(angle_deg.to_radians());
        match orbit {
            Orbit::Light => {
                for (k, (light, start)) in traced.lights.iter_mut().zip(&start_lights).enumerate() {
                    *light = match *start {
                        Light::Directional { direction, irradiance } => Light::Directional {
                            direction: turn * direction,
                            irradiance,
                        },
                        Light::Point { position, intensity } => Light::Point {
                            position: desc.camera.target + turn * (position - desc.camera.target),
                            intensity,
                        },
                    };
                    session.place_light(k, HairLight::of_scene(light).source);
                }
            }
            Orbit::Camera => {
                let c = &mut desc.camera;
                c.position = c.target + turn * (start_eye - c.target);
                traced.camera = Camera::new(c);
                session.place_camera(c.position, c.target, c.up);
            }
        }
        let r = render(&traced, tracer.as_ref(), spp, SEED, 1, |_| {});
        let realtime = session.converge().map_err(failed)?.capture.to_image();
        let frame = Frame {
            angle_deg,
            path: hair_mean(&r.image, &r.coverage),
            realtime: hair_mean(&realtime, &r.coverage),
        };
        eprintln!(
            "{} {angle_deg}°: path {:.4}, real-time {:.4}",
            orbit.name(),
            frame.path,
            frame.realtime
        );
        frames.push(frame);
    }
    Ok(frames)
}

/// `temporal.csv`: `orbit,angle_deg,path,realtime`.
pub fn frames_csv(orbits: &[(Orbit, Vec<Frame>)]) -> String {
    let mut csv = String::from("orbit,angle_deg,path,realtime\n");
    for (orbit, frames) in orbits {
        for f in frames {
            let _ = writeln!(csv, "{},{},{:.6},{:.6}", orbit.name(), f.angle_deg, f.path, f.realtime);
        }
    }
    csv
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn frames(path: &[f64], realtime: &[f64]) -> Vec<Frame> {
        path.iter()
            .zip(realtime)
            .enumerate()
            .map(|(k, (&path, &realtime))| Frame {
                angle_deg: k as f32,
                path,
                realtime,
            })
            .collect()
    }

    #[test]
    fn a_pop_stands_out_and_a_smooth_copy_does_not() {
        let path: Vec<f64> = (0..10).map(|k| 1.0 + 0.01 * k as f64).collect();
        let scaled: Vec<f64> = path.iter().map(|m| 0.8 * m).collect();
        let s = steps(&frames(&path, &scaled)).unwrap();
        assert!(
            (s.worst_ratio - 1.0).abs() < 0.01,
            "relative steps ignore a constant scale: {s:?}"
        );
        let mut popped = path.clone();
        for m in &mut popped[6..] {
            *m += 0.05;
        }
        let s = steps(&frames(&path, &popped)).unwrap();
        assert!(s.worst_ratio > 5.0 && s.at_deg == 5.0, "{s:?}");
        assert!(s.realtime_worst > 4.0 * s.path_worst, "{s:?}");
        assert!(steps(&frames(&[1.0], &[1.0])).is_none());
    }

    #[test]
    fn one_small_reference_step_is_not_a_pop() {
        // Steps growing by 0.001 a frame; one of the reference's is half what it should be (its noise).
        let series = |steps: &[f64]| {
            steps.iter().fold(vec![1.0], |mut m, d| {
                m.push(m.last().unwrap() + d);
                m
            })
        };
        let smooth: Vec<f64> = (1..14).map(|k| 1e-3 * k as f64).collect();
        let mut noisy = smooth.clone();
        noisy[8] *= 0.5;
        let s = steps(&frames(&series(&noisy), &series(&smooth))).unwrap();
        assert!(s.worst_ratio < 1.3, "{s:?}");
    }

    #[test]
    fn hair_mean_divides_by_the_hair_area() {
        let image = Image {
            width: 2,
            height: 1,
            pixels: vec![Vec3::splat(0.5), Vec3::ZERO],
        };
        assert_eq!(hair_mean(&image, &[0.5, 0.0]), 1.0);
    }
}
