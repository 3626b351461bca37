//! Headless rendering of a scene: offscreen camera and readback into a linear image (written as EXR and a
//! tonemapped PNG by `linear_image`, the same writers as the CPU reference's).
//! The same camera and lights as the CPU reference renderers read from the `*.scene.ron`.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use bevy::app::ScheduleRunnerPlugin;
use bevy::camera::{Hdr, RenderTarget};
use bevy::core_pipeline::prepass::DepthPrepass;
use bevy::core_pipeline::tonemapping::{DebandDither, Tonemapping};
use bevy::prelude::*;
use bevy::render::gpu_readback::{Readback, ReadbackComplete};
use bevy::render::render_resource::{TextureFormat, TextureUsages};
use bevy::window::ExitCondition;
use bevy::winit::WinitPlugin;
use thiserror::Error;

use super::HairRenderPlugin;
use super::deep_opacity::{DeepOpacityMaps, DeepOpacitySettings, MAX_GPU_RESOLUTION, PipelinesSettled};
use super::hair::{HairAssets, HairMaterialHandle, spawn_hair, spawn_head};
use super::lights::HairLight;
use super::luts::{CurrentTables, HairLook};
use super::material::{HairMaterial, HeadMaterial, MaterialOutput};
use super::progressive::{DEFAULT_SAMPLES, Progressive, progressive_camera};
use crate::dual::TableDims;
use crate::head::{HeadShape, HeadSphere};
use crate::scene::{Scene, SceneError};
use crate::strands::groom::GroomRecipe;
use crate::strands::{GroomFormat, Strands};

/// Frames with every pipeline compiled before the image is read back.
const SETTLED_FRAMES: u32 = 8;
/// Give up after this many frames (pipelines that never compile, a lost device).
const MAX_FRAMES: u32 = 5000;

/// A linear-radiance image read back from the GPU, row-major from the top, RGBA.
#[derive(Clone, Debug, PartialEq)]
pub struct Capture {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Pixels.
    pub pixels: Vec<[f32; 4]>,
}

/// Why a headless render failed.
#[derive(Debug, Error)]
pub enum RenderError {
    /// The scene or what it refers to.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// Nothing came back within [`MAX_FRAMES`] frames.
    #[error("no image after {MAX_FRAMES} frames (no GPU adapter, or pipelines that never compiled)")]
    NoImage,
    /// Writing an output image (the error names the file).
    #[error(transparent)]
    Write(#[from] crate::linear_image::ImageError),
    /// A view that kept accumulating (restarted every frame) for this many frames after its target was cut to one
    /// sample.
    #[error("the view never went idle within {0} frames: something restarts its accumulation every frame")]
    NeverIdle(u32),
    /// Deep opacity maps larger than the GPU path draws.
    #[error("deep-opacity map resolution {0} is above the GPU's {MAX_GPU_RESOLUTION} texels a side")]
    MapResolution(u32),
    /// No Vulkan driver is installed, so Bevy would find no adapter (and panic).
    #[error(
        "no Vulkan driver installed (no ICD file in {}): the real-time renderer needs one; on Debian or Ubuntu: apt-get install mesa-vulkan-drivers libvulkan1",
        ICD_DIRS.join(", ")
    )]
    NoVulkanDriver,
}

/// Where the Vulkan loader looks for driver manifests (ICD files) on Linux, besides `$XDG_DATA_DIRS` and
/// `~/.local/share`.
pub const ICD_DIRS: [&str; 3] = [
    "/usr/share/vulkan/icd.d",
    "/etc/vulkan/icd.d",
    "/usr/local/share/vulkan/icd.d",
];

/// Whether a Vulkan driver is installed: a manifest in a directory the loader searches, or one named by
/// `VK_ICD_FILENAMES` / `VK_DRIVER_FILES`. Always true off Linux, where drivers are found another way.
pub fn vulkan_driver_installed() -> bool {
    if !cfg!(target_os = "linux")
        || ["VK_ICD_FILENAMES", "VK_DRIVER_FILES"]
            .iter()
            .any(|v| std::env::var_os(v).is_some())
    {
        return true;
    }
    let xdg = std::env::var("XDG_DATA_DIRS").unwrap_or_default();
    let home = std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share/vulkan/icd.d"));
    any_manifest(
        ICD_DIRS
            .iter()
            .map(PathBuf::from)
            .chain(
                xdg.split(':')
                    .filter(|d| !d.is_empty())
                    .map(|d| Path::new(d).join("vulkan/icd.d")),
            )
            .chain(home),
    )
}

/// Whether any of `dirs` holds a file (a driver manifest).
fn any_manifest(dirs: impl IntoIterator<Item = PathBuf>) -> bool {
    dirs.into_iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .next()
        .is_some()
}

impl RenderRequest {
    /// The request, or why the GPU cannot draw it (no Vulkan driver, maps too large).
    pub fn checked(self) -> Result<Self, RenderError> {
        if !vulkan_driver_installed() {
            return Err(RenderError::NoVulkanDriver);
        }
        match self.deep_opacity.resolution {
            r if r > MAX_GPU_RESOLUTION => Err(RenderError::MapResolution(r)),
            _ => Ok(self),
        }
    }
}

/// What to render.
#[derive(Clone, Debug)]
pub struct RenderRequest {
    /// The groom.
    pub strands: Strands,
    /// The look.
    pub look: HairLook,
    /// Lights (directional; point lights are not drawn by the real-time path yet).
    pub lights: Vec<HairLight>,
    /// Camera: eye, target, up, vertical fov (degrees), resolution.
    pub camera: crate::scene::CameraDesc,
    /// Background radiance, linear RGB.
    pub background: Vec3,
    /// Deep-opacity settings.
    pub deep_opacity: DeepOpacitySettings,
    /// What the hair material outputs (radiance unless a test asks for a debug view).
    pub output: MaterialOutput,
    /// The scene's head (`crate::head`): drawn as skin, hiding and shadowing the hair.
    pub head: Option<HeadShape>,
    /// Jittered samples the image averages ([`Progressive`]); 1 is one sample at the pixel centres.
    pub samples: u32,
}

impl RenderRequest {
    /// The request a scene file describes (its directional lights, its look, its table resolution).
    pub fn from_scene(path: &Path) -> Result<Self, SceneError> {
        let scene = Scene::load(path)?;
        let head = scene.head_shape(path)?;
        Ok(Self {
            head,
            ..Self::new(&scene, scene.strands(path)?, scene.fiber_params(path)?)
        })
    }

    /// The shipped default scene, groom and look, embedded in the binary (needs no files).
    pub fn embedded_default() -> Self {
        let scene = Scene::from_ron(DEFAULT_SCENE.as_bytes(), Path::new("default.scene.ron"))
            .expect("the embedded scene is valid");
        let strands = crate::strands::parse(
            GroomFormat::GroomRon,
            Path::new("parted.groom.ron"),
            DEFAULT_GROOM.as_bytes(),
        )
        .expect("the embedded groom is valid");
        let fiber = crate::presets::shipped("blond").expect("the embedded look is valid");
        let scalp = ron::from_str::<GroomRecipe>(DEFAULT_GROOM)
            .expect("the embedded groom is valid")
            .scalp;
        Self {
            head: scene
                .head
                .as_ref()
                .map(|_| HeadShape::Sphere(HeadSphere::in_scalp(scalp.center, scalp.radius))),
            ..Self::new(&scene, strands, fiber)
        }
    }

    /// A request from a scene with its strands and look resolved.
    pub fn new(scene: &Scene, strands: Strands, fiber: crate::fiber::FiberParams) -> Self {
        let lights = scene.lights.iter().map(HairLight::of_scene).collect();
        let dims = TableDims {
            theta: scene.render.theta_samples,
            ..TableDims::default()
        };
        let deep_opacity = DeepOpacitySettings {
            layers: scene.render.deep_opacity_layers,
            ..default()
        };
        Self {
            strands,
            look: HairLook {
                fiber,
                terms: crate::render::luts::REALTIME_TERMS,
                dims,
            },
            lights,
            camera: scene.camera.clone(),
            background: scene.background,
            deep_opacity,
            output: MaterialOutput::Radiance,
            head: None,
            samples: DEFAULT_SAMPLES,
        }
    }
}

/// The default scene, embedded.
pub const DEFAULT_SCENE: &str = include_str!("../../assets/scenes/default.scene.ron");
/// The default scene's groom recipe, embedded.
pub const DEFAULT_GROOM: &str = include_str!("../../assets/grooms/parted.groom.ron");

#[derive(Resource)]
struct Pending {
    request: RenderRequest,
    target: Handle<Image>,
    settled_frames: u32,
    frames: u32,
    asked: bool,
    result: Arc<Mutex<Option<Capture>>>,
}

/// The headless app for a request, rendering into a new Rgba32Float image (returned with it).
pub fn headless_app(request: RenderRequest, result: Arc<Mutex<Option<Capture>>>) -> App {
    let mut app = App::new();
    app.add_plugins(
        DefaultPlugins
            .set(WindowPlugin {
                primary_window: None,
                exit_condition: ExitCondition::DontExit,
                ..default()
            })
            .disable::<WinitPlugin>(),
    )
    .add_plugins(HairRenderPlugin)
    .insert_resource(request.look.clone())
    .insert_resource(request.deep_opacity.clone())
    .insert_resource(ClearColor(Color::linear_rgba(
        request.background.x,
        request.background.y,
        request.background.z,
        0.0,
    )));
    let (w, h) = request.camera.resolution;
    let mut target = Image::new_target_texture(w, h, TextureFormat::Rgba32Float, None);
    target.texture_descriptor.usage |= TextureUsages::COPY_SRC;
    let target = app.world_mut().resource_mut::<Assets<Image>>().add(target);
    app.insert_resource(Pending {
        request,
        target,
        settled_frames: 0,
        frames: 0,
        asked: false,
        result,
    })
    .add_systems(Startup, setup);
    app
}

/// Renders offscreen and returns the linear image (blocks until done).
pub fn render(request: RenderRequest) -> Result<Capture, RenderError> {
    let result = Arc::new(Mutex::new(None));
    let mut app = headless_app(request.checked()?, result.clone());
    app.add_plugins(ScheduleRunnerPlugin::run_loop(Duration::ZERO))
        .add_systems(Last, drive);
    app.run();
    let capture = result.lock().map_err(|_| RenderError::NoImage)?.take();
    capture.ok_or(RenderError::NoImage)
}

/// Updates `app` until [`everything_drawn`] has held for more than ten frames in a row (at most 5000 frames).
pub fn settle(app: &mut App) -> Result<(), RenderError> {
    let mut drawn = 0;
    for _ in 0..5000 {
        app.update();
        drawn = if everything_drawn(app.world_mut()) {
            drawn + 1
        } else {
            0
        };
        if drawn > 10 {
            return Ok(());
        }
    }
    Err(RenderError::NoImage)
}

/// True once the tables are in, the maps are drawn and every pipeline has compiled.
pub fn everything_drawn(world: &mut World) -> bool {
    let settled = world.resource::<PipelinesSettled>().0.load(Ordering::Relaxed);
    let tables = world.contains_resource::<CurrentTables>();
    let mut maps = world.query::<&DeepOpacityMaps>();
    settled && tables && maps.iter(world).all(|m| m.frames_left == 0)
}

fn setup(
    mut commands: Commands,
    pending: Res<Pending>,
    settings: Res<DeepOpacitySettings>,
    mut assets: HairAssets,
    mut heads: ResMut<Assets<HeadMaterial>>,
) {
    let r = &pending.request;
    spawn_hair(&mut commands, &mut assets, &r.strands, &r.lights, &settings);
    if let Some(head) = &r.head {
        spawn_head(&mut commands, &mut assets, &mut heads, head);
    }
    if r.output != MaterialOutput::Radiance {
        let output = r.output;
        commands.queue(move |world: &mut World| {
            let handle = world.resource::<HairMaterialHandle>().0.clone();
            if let Some(mut m) = world.resource_mut::<Assets<HairMaterial>>().get_mut(&handle) {
                m.key.output = output;
            }
        });
    }
    let c = &r.camera;
    let (w, h) = c.resolution;
    commands.spawn((
        Camera3d::default(),
        Camera { order: 0, ..default() },
        RenderTarget::Image(pending.target.clone().into()),
        Hdr,
        Msaa::Off,
        DepthPrepass,
        progressive_camera(r.samples),
        Tonemapping::None,
        DebandDither::Disabled,
        Projection::Perspective(PerspectiveProjection {
            fov: c.fov_y_deg.to_radians(),
            aspect_ratio: w as f32 / h as f32,
            ..default()
        }),
        Transform::from_translation(c.position).looking_at(c.target, c.up),
    ));
}

/// The camera target of a headless app and its resolution.
pub(super) fn target_of(world: &World) -> (Handle<Image>, (u32, u32)) {
    let pending = world.resource::<Pending>();
    (pending.target.clone(), pending.request.camera.resolution)
}

/// True once every progressive camera holds all its samples.
pub fn converged(world: &mut World) -> bool {
    let mut cameras = world.query::<&Progressive>();
    cameras.iter(world).all(Progressive::converged)
}

/// Waits until everything is drawn ([`everything_drawn`]) and the image has converged, for a few frames, then
/// reads back once.
fn drive(world: &mut World) {
    let ready = everything_drawn(world) && converged(world);
    let mut pending = world.resource_mut::<Pending>();
    pending.frames += 1;
    if pending.result.lock().is_ok_and(|r| r.is_some()) || pending.frames > MAX_FRAMES {
        world.write_message(AppExit::Success);
        return;
    }
    pending.settled_frames = if ready { pending.settled_frames + 1 } else { 0 };
    if pending.asked || pending.settled_frames < SETTLED_FRAMES {
        return;
    }
    pending.asked = true;
    let (target, resolution, slot) = (
        pending.target.clone(),
        pending.request.camera.resolution,
        pending.result.clone(),
    );
    read_back(world, target, resolution, slot);
}

/// RGBA f32 pixels from little-endian GPU bytes, 16 a pixel.
pub(crate) fn rgba_f32(bytes: &[u8]) -> impl Iterator<Item = [f32; 4]> + '_ {
    bytes
        .chunks_exact(16)
        .map(|p| std::array::from_fn(|c| f32::from_le_bytes([p[4 * c], p[4 * c + 1], p[4 * c + 2], p[4 * c + 3]])))
}

/// Spawns a one-off readback of the camera target; its observer decodes the Rgba32Float rows into `slot`.
pub(super) fn read_back(
    world: &mut World,
    target: Handle<Image>,
    (w, h): (u32, u32),
    slot: Arc<Mutex<Option<Capture>>>,
) {
    world
        .spawn(Readback::texture(target))
        .observe(move |event: On<ReadbackComplete>, mut commands: Commands| {
            let row = (w as usize * 16).div_ceil(256) * 256;
            let pixels = (0..h as usize)
                .flat_map(|y| rgba_f32(&event.data[y * row..y * row + w as usize * 16]))
                .collect();
            if let Ok(mut r) = slot.lock() {
                *r = Some(Capture {
                    width: w,
                    height: h,
                    pixels,
                });
            }
            commands.entity(event.entity).despawn();
        });
}

impl Capture {
    /// The capture as a linear RGB image (alpha dropped), for the writers and metrics the CPU reference uses.
    pub fn to_image(&self) -> crate::linear_image::Image {
        crate::linear_image::Image {
            width: self.width,
            height: self.height,
            pixels: self.pixels.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A driver counts as installed only where a searched directory holds a manifest.
    #[test]
    fn a_driver_is_a_manifest_in_a_searched_directory() {
        let dir = std::env::temp_dir().join(format!("hair-lookdev-icd-{}", std::process::id()));
        let (empty, with) = (dir.join("empty"), dir.join("with"));
        std::fs::create_dir_all(&empty).unwrap();
        std::fs::create_dir_all(&with).unwrap();
        assert!(!any_manifest([dir.join("missing"), empty.clone()]));
        std::fs::write(with.join("lvp_icd.x86_64.json"), "{}").unwrap();
        assert!(any_manifest([empty, with]));
        std::fs::remove_dir_all(dir).unwrap();
    }
}
