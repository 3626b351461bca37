//! Export of a scene to Mitsuba 3 (`scalar_rgb`: `path` integrator, `hair` BSDF, `bsplinecurve` shape), so
//! that the ground truth can be checked against an independent renderer on the same geometry and fibre.
//!
//! Mapping: strands → a `bsplinecurve` text file (`x y z radius` per control point, an empty line between
//! strands; each strand's end points repeated three times so the cubic B-spline reaches them). Mitsuba's hair
//! BSDF "is meant to be used with the bsplinecurve shape": exported as `linearcurve` the same scenes came out
//! 6–21 % off ours, colour-dependently. A B-spline through a polyline's points is smoother than the polyline
//! (a wave sampled 8 points per wavelength keeps 89 % of its amplitude), so compare on densely sampled strands
//! (`tests/mitsuba_compare.py` uses 128 points per strand, where the two curves agree within 1 %);
//! Chiang fibre → `hair` with `sigma_a` (per unit radius, as here and in pbrt), `longitudinal_roughness` β_m,
//! `azimuthal_roughness` β_n, `scale_tilt` α (degrees), `int_ior` η; lights → `directional` (`irradiance`)
//! and `point` (`intensity`); background → `constant` (seen by camera rays and lighting the hair, as in
//! our tracer); camera → `perspective`, vertical fov, `box` pixel filter (our uniform pixel jitter);
//! integrator → `path`, unbounded depth, roulette after 32 bounces (as our tracer).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::fiber::{FiberModel, FiberParams};
use crate::scene::{Light, Scene};
use crate::strands::Strands;

/// Why the export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// Only Chiang fibres exist in Mitsuba's `hair` BSDF.
    #[error("Mitsuba's `hair` BSDF is Chiang 2016; this fibre is Marschner")]
    Model,
    /// The project's head absorbs light and is not shadowed by the hair (`crate::head`); a Mitsuba surface
    /// would do both, so the two renders would not be of one scene.
    #[error(
        "the scene has a head, which Mitsuba would render as a different surface (see src/head.rs); leave out `head` to export"
    )]
    Head,
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

fn v3(v: Vec3) -> String {
    format!("{}, {}, {}", v.x, v.y, v.z)
}

/// The scene XML, referring to the curve file `curves` (a path relative to the XML) and rendering `spp`
/// samples per pixel.
pub fn scene_xml(scene: &Scene, fiber: &FiberParams, curves: &str, spp: u32) -> Result<String, ExportError> {
    if scene.head.is_some() {
        return Err(ExportError::Head);
    }
    let FiberModel::Chiang(lobes) = &fiber.model else {
        return Err(ExportError::Model);
    };
    let c = &scene.camera;
    let mut x = String::new();
    let _ = writeln!(x, "<scene version=\"3.0.0\">");
    let _ = writeln!(
        x,
        "  <integrator type=\"path\"><integer name=\"max_depth\" value=\"-1\"/><integer name=\"rr_depth\" value=\"32\"/></integrator>"
    );
    let _ = writeln!(x, "  <sensor type=\"perspective\">");
    let _ = writeln!(
        x,
        "    <float name=\"fov\" value=\"{}\"/><string name=\"fov_axis\" value=\"y\"/>",
        c.fov_y_deg
    );
    let _ = writeln!(
        x,
        "    <transform name=\"to_world\"><lookat origin=\"{}\" target=\"{}\" up=\"{}\"/></transform>",
        v3(c.position),
        v3(c.target),
        v3(c.up)
    );
    let _ = writeln!(
        x,
        "    <sampler type=\"independent\"><integer name=\"sample_count\" value=\"{spp}\"/></sampler>"
    );
    let _ = writeln!(
        x,
        "    <film type=\"hdrfilm\"><integer name=\"width\" value=\"{}\"/><integer name=\"height\" value=\"{}\"/>\
         <rfilter type=\"box\"/><string name=\"pixel_format\" value=\"rgb\"/></film>",
        c.resolution.0, c.resolution.1
    );
    let _ = writeln!(x, "  </sensor>");
    let _ = writeln!(
        x,
        "  <shape type=\"bsplinecurve\"><string name=\"filename\" value=\"{curves}\"/>"
    );
    let _ = writeln!(
        x,
        "    <bsdf type=\"hair\"><rgb name=\"sigma_a\" value=\"{}\"/><float name=\"longitudinal_roughness\" value=\"{}\"/>\
         <float name=\"azimuthal_roughness\" value=\"{}\"/><float name=\"scale_tilt\" value=\"{}\"/>\
         <float name=\"int_ior\" value=\"{}\"/></bsdf>",
        v3(fiber.sigma_a()),
        lobes.beta_m,
        lobes.beta_n,
        lobes.alpha_deg,
        fiber.eta
    );
    let _ = writeln!(x, "  </shape>");
    for light in &scene.lights {
        let _ = match light {
            Light::Directional { direction, irradiance } => writeln!(
                x,
                "  <emitter type=\"directional\"><vector name=\"direction\" value=\"{}\"/><rgb name=\"irradiance\" value=\"{}\"/></emitter>",
                v3(direction.normalize()),
                v3(*irradiance)
            ),
            Light::Point { position, intensity } => writeln!(
                x,
                "  <emitter type=\"point\"><point name=\"position\" value=\"{}\"/><rgb name=\"intensity\" value=\"{}\"/></emitter>",
                v3(*position),
                v3(*intensity)
            ),
        };
    }
    if scene.background != Vec3::ZERO {
        let _ = writeln!(
            x,
            "  <emitter type=\"constant\"><rgb name=\"radiance\" value=\"{}\"/></emitter>",
            v3(scene.background)
        );
    }
    x.push_str("</scene>\n");
    Ok(x)
}

/// The strands as a Mitsuba `bsplinecurve` file: `x y z radius` per control point, each strand's first and
/// last point written three times (a clamped cubic B-spline passes through them), an empty line between strands.
pub fn curves_text(strands: &Strands) -> String {
    let mut s = String::with_capacity(40 * (strands.point_count() + 4 * strands.strand_count()));
    for range in strands.ranges() {
        let (first, last) = (range.start, range.end - 1);
        for i in std::iter::repeat_n(first, 2)
            .chain(range)
            .chain(std::iter::repeat_n(last, 2))
        {
            let p = strands.points[i];
            let _ = writeln!(s, "{} {} {} {}", p.x, p.y, p.z, strands.radius[i]);
        }
        s.push('\n');
    }
    s
}

/// Writes `xml` (the scene) and `<xml stem>.curves.txt` next to it; returns the curve file's path.
pub fn export(
    scene: &Scene,
    strands: &Strands,
    fiber: &FiberParams,
    spp: u32,
    xml: &Path,
) -> Result<PathBuf, ExportError> {
    let stem = xml
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into());
    let curves_name = format!("{stem}.curves.txt");
    let curves = xml.with_file_name(&curves_name);
    let text = scene_xml(scene, fiber, &curves_name, spp)?;
    let write = |path: &Path, data: String| {
        std::fs::write(path, data).map_err(|source| ExportError::Io {
            path: path.into(),
            source,
        })
    };
    write(&curves, curves_text(strands))?;
    write(xml, text)?;
    Ok(curves)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xml_names_every_part_and_curves_separate_strands() {
        let src = crate::package_dir().join("assets/scenes/blond_side.scene.ron");
        let scene = Scene::load(&src).unwrap();
        let fiber = scene.fiber_params(&src).unwrap();
        let xml = scene_xml(&scene, &fiber, "c.txt", 16).unwrap();
        for needle in [
            "type=\"hair\"",
            "bsplinecurve",
            "fov_axis\" value=\"y\"",
            "sample_count\" value=\"16\"",
            "directional",
        ] {
            assert!(xml.contains(needle), "{needle}\n{xml}");
        }
        let strands = Strands::from_polylines([&[Vec3::ZERO, Vec3::X][..], &[Vec3::Y, Vec3::Z]], 0.5);
        assert_eq!(
            curves_text(&strands),
            "0 0 0 0.5\n0 0 0 0.5\n0 0 0 0.5\n1 0 0 0.5\n1 0 0 0.5\n1 0 0 0.5\n\n\
             0 1 0 0.5\n0 1 0 0.5\n0 1 0 0.5\n0 0 1 0.5\n0 0 1 0.5\n0 0 1 0.5\n\n"
        );
    }
}
