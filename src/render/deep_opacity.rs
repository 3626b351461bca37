//! Deep opacity maps (Yuksel & Keyser 2008) per shadow-casting directional light, rendered by Bevy cameras:
//! pass 1 draws the hair's nearest depth from the light (opaque, depth-tested), pass 2 adds every hair
//! fragment's coverage into the layer its depth falls in (additive), four layers per RGBA target.
//! The maps are rebuilt only when the light, the hair or the settings change: the cameras are switched on for
//! the frames it takes, then off, and [`DeepOpacityRebuilds`] counts the rebuilds.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use bevy::camera::visibility::RenderLayers;
use bevy::camera::{Hdr, RenderTarget, ScalingMode};
use bevy::core_pipeline::tonemapping::{DebandDither, Tonemapping};
use bevy::mesh::MeshVertexBufferLayoutRef;
use bevy::pbr::{MaterialPipeline, MaterialPipelineKey};
use bevy::prelude::*;
use bevy::render::render_resource::{
    AsBindGroup, BlendComponent, BlendFactor, BlendOperation, BlendState, CompareFunction, RenderPipelineDescriptor, ShaderType,
    SpecializedMeshPipelineError, TextureFormat, TextureUsages,
};
use bevy::shader::ShaderRef;

use super::material::ribbon_pipeline;
use super::shaders;

/// Most layers the maps hold (two RGBA targets).
pub const MAX_LAYERS: usize = 8;
/// Depth written where no hair is: past every layer (fits Rgba16Float).
pub const NO_HAIR_DEPTH: f32 = 1.0e4;
/// Frames the cameras stay on after the render world reports every pipeline compiled (lavapipe compiles
/// pipelines asynchronously; a pass drawn before its pipeline exists draws nothing).
const SETTLE_FRAMES: u32 = 2;

/// Deep-opacity settings (the UI edits these; a change rebuilds every light's maps).
#[derive(Resource, Clone, Debug, PartialEq, Reflect)]
pub struct DeepOpacitySettings {
    /// Layers in use, 1–8 (default 4).
    pub layers: u32,
    /// Cumulative far end of each layer past the first hair, scene units (increasing).
    pub layer_ends: [f32; MAX_LAYERS],
    /// Map resolution, texels per side.
    pub resolution: u32,
}

impl Default for DeepOpacitySettings {
    /// Four layers ending 2, 5, 10 and 20 mm past the first hair (growing, as the paper's), 512² maps.
    fn default() -> Self {
        Self { layers: 4, layer_ends: [0.002, 0.005, 0.01, 0.02, 0.03, 0.045, 0.065, 0.09], resolution: 512 }
    }
}

impl DeepOpacitySettings {
    /// Layer ends 1–4 and 5–8 as the shader takes them.
    pub fn ends(&self) -> (Vec4, Vec4) {
        let e = self.layer_ends;
        (Vec4::new(e[0], e[1], e[2], e[3]), Vec4::new(e[4], e[5], e[6], e[7]))
    }
}

/// Cumulative hair count at `dz` past the first hair: whole layers before it plus a linear share of its own
/// (the CPU twin of `layered_count` in `shaders/hair/deep_opacity.wgsl`).
pub fn layered_count(dz: f32, counts: &[f32], ends: &[f32]) -> f32 {
    let (mut n, mut start) = (0.0, 0.0);
    for (c, &end) in counts.iter().zip(ends) {
        if dz >= end {
            n += c;
        } else {
            n += c * (dz - start).max(0.0) / (end - start).max(1e-9);
            break;
        }
        start = end;
    }
    n
}

/// A directional light the hair is shaded with.
#[derive(Component, Clone, Debug, PartialEq)]
pub struct HairLight {
    /// Unit direction towards the light.
    pub direction: Vec3,
    /// Irradiance on a surface facing the light, W/m², RGB.
    pub irradiance: Vec3,
    /// Whether the light casts deep-opacity shadows.
    pub deep_opacity: bool,
}

/// Rebuild counter and cost (the tests and the stats line read it).
#[derive(Resource, Debug, Default, Clone, Copy, PartialEq)]
pub struct DeepOpacityRebuilds {
    /// Rebuilds requested since start-up (one per change, however many frames it takes to draw).
    pub count: u64,
    /// Wall time the last rebuild added to the frames that drew it, ms: their frame times minus the idle
    /// frame time (an estimate: the passes run on the GPU, whose time the frame time includes).
    pub last_ms: f32,
}

/// Frames after a rebuild starts whose time is charged to it (the frames that draw the maps, and one more
/// for a renderer pipelined a frame behind).
const CHARGED_FRAMES: u32 = SETTLE_FRAMES + 1;

/// Frame-time bookkeeping for [`DeepOpacityRebuilds::last_ms`]: the smoothed idle frame time, and the
/// rebuild being charged.
#[derive(Debug, Default)]
pub struct RebuildClock {
    idle_ms: Option<f32>,
    charging: u32,
    extra_ms: f32,
}

impl RebuildClock {
    /// Takes one frame's time; `rebuild_started` when a rebuild began drawing this frame. While a rebuild is
    /// charged, the time above the idle frame adds to it, and after [`CHARGED_FRAMES`] frames its total is
    /// returned; otherwise the frame updates the idle time (exponential mean over about ten frames).
    pub fn frame(&mut self, frame_ms: f32, rebuild_started: bool) -> Option<f32> {
        if self.charging > 0 {
            self.extra_ms += (frame_ms - self.idle_ms.unwrap_or(frame_ms)).max(0.0);
            self.charging -= 1;
            return (self.charging == 0).then_some(self.extra_ms);
        }
        if rebuild_started {
            (self.charging, self.extra_ms) = (CHARGED_FRAMES, 0.0);
        } else {
            self.idle_ms = Some(self.idle_ms.map_or(frame_ms, |idle| idle + 0.1 * (frame_ms - idle)));
        }
        None
    }
}

/// Feeds the frame times to the [`RebuildClock`] and publishes each finished rebuild's cost.
pub fn time_rebuilds(time: Res<Time<Real>>, maps: Query<&DeepOpacityMaps>, mut rebuilds: ResMut<DeepOpacityRebuilds>, mut clock: Local<RebuildClock>) {
    let started = maps.iter().any(|m| m.frames_left == SETTLE_FRAMES);
    if let Some(ms) = clock.frame(time.delta_secs() * 1e3, started) {
        rebuilds.last_ms = ms;
    }
}

/// Set by the render world when no pipeline is waiting to compile.
#[derive(Resource, Clone, Default)]
pub struct PipelinesSettled(pub Arc<AtomicBool>);

/// The deep opacity maps of one light and the cameras that draw them.
#[derive(Component, Clone, Debug)]
pub struct DeepOpacityMaps {
    /// Slot in the hair material (0 or 1).
    pub slot: usize,
    /// Nearest hair depth (R of an Rgba16Float texture).
    pub depth: Handle<Image>,
    /// Layer counts: layers 1–4, and 5–8 (drawn only when more than four are in use).
    pub layers: [Handle<Image>; 2],
    /// World → the light's clip space.
    pub clip_from_world: Mat4,
    /// The pass-1 camera, then the two pass-2 cameras.
    pub cameras: [Entity; 3],
    /// Frames left to keep the cameras on.
    pub frames_left: u32,
}

/// Bounds of the hair the maps must cover (world space).
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct HairBounds {
    /// Minimum corner.
    pub min: Vec3,
    /// Maximum corner.
    pub max: Vec3,
}

/// Uniform of both passes (`DomPass` in the WGSL).
#[derive(Clone, Copy, Debug, Default, PartialEq, ShaderType)]
pub struct DomPass {
    /// xyz: unit direction towards the light.
    pub direction: Vec4,
    /// Layer ends 1–4.
    pub layer_ends_lo: Vec4,
    /// Layer ends 5–8.
    pub layer_ends_hi: Vec4,
    /// x: first layer of this target (0 or 4), y: layers in use.
    pub layers: UVec4,
}

/// Pass 1 material: writes the depth along the light direction.
#[derive(Asset, TypePath, AsBindGroup, Clone, Debug)]
pub struct DomDepthMaterial {
    /// Pass uniform.
    #[uniform(0)]
    pub pass: DomPass,
}

impl Material for DomDepthMaterial {
    fn vertex_shader() -> ShaderRef {
        shaders::DOM_DEPTH.into()
    }
    fn fragment_shader() -> ShaderRef {
        shaders::DOM_DEPTH.into()
    }
    fn enable_prepass() -> bool {
        false
    }
    fn enable_shadows() -> bool {
        false
    }
    fn specialize(
        _pipeline: &MaterialPipeline,
        descriptor: &mut RenderPipelineDescriptor,
        layout: &MeshVertexBufferLayoutRef,
        _key: MaterialPipelineKey<Self>,
    ) -> Result<(), SpecializedMeshPipelineError> {
        ribbon_pipeline(descriptor, layout)?;
        Ok(())
    }
}

/// Pass 2 material: adds coverage to the fragment's layer.
#[derive(Asset, TypePath, AsBindGroup, Clone, Debug)]
pub struct DomLayersMaterial {
    /// Pass uniform.
    #[uniform(0)]
    pub pass: DomPass,
    /// Pass 1's output.
    #[texture(1)]
    pub first_depth: Handle<Image>,
}

impl Material for DomLayersMaterial {
    fn vertex_shader() -> ShaderRef {
        shaders::DOM_LAYERS.into()
    }
    fn fragment_shader() -> ShaderRef {
        shaders::DOM_LAYERS.into()
    }
    fn alpha_mode(&self) -> AlphaMode {
        AlphaMode::Add
    }
    fn enable_prepass() -> bool {
        false
    }
    fn enable_shadows() -> bool {
        false
    }
    fn specialize(
        _pipeline: &MaterialPipeline,
        descriptor: &mut RenderPipelineDescriptor,
        layout: &MeshVertexBufferLayoutRef,
        _key: MaterialPipelineKey<Self>,
    ) -> Result<(), SpecializedMeshPipelineError> {
        ribbon_pipeline(descriptor, layout)?;
        let add = BlendComponent { src_factor: BlendFactor::One, dst_factor: BlendFactor::One, operation: BlendOperation::Add };
        if let Some(fragment) = descriptor.fragment.as_mut() {
            for target in fragment.targets.iter_mut().flatten() {
                target.blend = Some(BlendState { color: add, alpha: add });
            }
        }
        // Every fragment counts: no depth test (pass 2 has no depth of its own) and no depth writes.
        if let Some(depth) = descriptor.depth_stencil.as_mut() {
            depth.depth_write_enabled = Some(false);
            depth.depth_compare = Some(CompareFunction::Always);
        }
        Ok(())
    }
}

/// An Rgba16Float render target that materials can sample.
pub fn float_target(width: u32, height: u32) -> Image {
    let mut image = Image::new_target_texture(width, height, TextureFormat::Rgba16Float, None);
    image.texture_descriptor.usage |= TextureUsages::COPY_SRC | TextureUsages::TEXTURE_BINDING;
    image
}

/// Render layers of light `slot`'s passes: 1 + 3·slot (depth), then two for the layer halves.
pub fn pass_layers(slot: usize) -> [RenderLayers; 3] {
    std::array::from_fn(|k| RenderLayers::layer(1 + 3 * slot + k))
}

/// The light's view: looking along −direction at the bounds' centre, an orthographic box around the bounds.
pub fn light_view(direction: Vec3, bounds: HairBounds) -> (Transform, f32, Mat4) {
    let centre = 0.5 * (bounds.min + bounds.max);
    let radius = (0.5 * (bounds.max - bounds.min).length()).max(1e-3) * 1.05;
    let dir = direction.normalize_or(Vec3::Y);
    let up = if dir.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
    let transform = Transform::from_translation(centre + dir * 2.0 * radius).looking_at(centre, up);
    let clip_from_view = Mat4::orthographic_rh(-radius, radius, -radius, radius, 4.0 * radius, 0.0);
    (transform, 2.0 * radius, clip_from_view * transform.to_matrix().inverse())
}

/// Spawns a light's maps: images, the three cameras and the hair proxies drawn by them.
pub fn spawn_maps(
    commands: &mut Commands,
    assets: &mut super::hair::HairAssets,
    hair_mesh: &Handle<Mesh>,
    slot: usize,
    settings: &DeepOpacitySettings,
) -> DeepOpacityMaps {
    let r = settings.resolution;
    let depth = assets.images.add(float_target(r, r));
    let layers: [Handle<Image>; 2] = std::array::from_fn(|_| assets.images.add(float_target(r, r)));
    let render_layers = pass_layers(slot);
    let ortho = |size: f32| {
        Projection::Orthographic(OrthographicProjection {
            scaling_mode: ScalingMode::Fixed { width: size, height: size },
            ..OrthographicProjection::default_3d()
        })
    };
    let camera = |order: isize, clear: ClearColorConfig| Camera {
        order: -10 + 3 * slot as isize + order,
        is_active: false,
        clear_color: clear,
        ..default()
    };
    let common = (Camera3d::default(), Hdr, Msaa::Off, Tonemapping::None, DebandDither::Disabled);
    let depth_cam = commands
        .spawn((
            common.clone(),
            camera(0, ClearColorConfig::Custom(Color::linear_rgba(NO_HAIR_DEPTH, 0.0, 0.0, 1.0))),
            RenderTarget::Image(depth.clone().into()),
            ortho(1.0),
            render_layers[0].clone(),
        ))
        .id();
    let layer_cams: [Entity; 2] = std::array::from_fn(|half| {
        commands
            .spawn((
                common.clone(),
                camera(1 + half as isize, ClearColorConfig::Custom(Color::linear_rgba(0.0, 0.0, 0.0, 0.0))),
                RenderTarget::Image(layers[half].clone().into()),
                ortho(1.0),
                render_layers[1 + half].clone(),
            ))
            .id()
    });
    let pass = DomPass::default();
    commands.spawn((Mesh3d(hair_mesh.clone()), MeshMaterial3d(assets.depth.add(DomDepthMaterial { pass })), render_layers[0].clone()));
    for half in 0..2 {
        let material = DomLayersMaterial { pass, first_depth: depth.clone() };
        commands.spawn((Mesh3d(hair_mesh.clone()), MeshMaterial3d(assets.layers.add(material)), render_layers[1 + half].clone()));
    }
    DeepOpacityMaps { slot, depth, layers, clip_from_world: Mat4::IDENTITY, cameras: [depth_cam, layer_cams[0], layer_cams[1]], frames_left: 0 }
}

/// Rebuilds the maps of lights that moved (or of every light when the hair or the settings changed):
/// aims the cameras, writes the pass uniforms, switches the cameras on and counts one rebuild per change.
#[allow(clippy::too_many_arguments)]
pub fn request_rebuilds(
    mut lights: Query<(Ref<HairLight>, &mut DeepOpacityMaps)>,
    settings: Res<DeepOpacitySettings>,
    bounds: Res<HairBounds>,
    mut cameras: Query<(&mut Camera, &mut Transform, &mut Projection)>,
    mut depth_materials: ResMut<Assets<DomDepthMaterial>>,
    mut layer_materials: ResMut<Assets<DomLayersMaterial>>,
    proxies: Query<(Option<&MeshMaterial3d<DomDepthMaterial>>, Option<&MeshMaterial3d<DomLayersMaterial>>, &RenderLayers)>,
    mut rebuilds: ResMut<DeepOpacityRebuilds>,
) {
    let global = settings.is_changed() || bounds.is_changed();
    for (light, mut maps) in &mut lights {
        if !(global || light.is_changed()) || !light.deep_opacity {
            continue;
        }
        rebuilds.count += 1;
        let (transform, size, clip_from_world) = light_view(light.direction, *bounds);
        maps.clip_from_world = clip_from_world;
        maps.frames_left = SETTLE_FRAMES;
        // The right half (layers 5–8) is drawn only when more than four layers are in use.
        let in_use = if settings.layers > 4 { 3 } else { 2 };
        for (k, &entity) in maps.cameras.iter().enumerate() {
            if let Ok((mut camera, mut t, mut projection)) = cameras.get_mut(entity) {
                camera.is_active = k < in_use;
                *t = transform;
                if let Projection::Orthographic(o) = projection.as_mut() {
                    o.scaling_mode = ScalingMode::Fixed { width: size, height: size };
                    o.near = 0.0;
                    o.far = 4.0 * size;
                }
            }
        }
        let (lo, hi) = settings.ends();
        let layers = pass_layers(maps.slot);
        for (depth_mat, layer_mat, rl) in &proxies {
            let half = if *rl == layers[1] { 0 } else if *rl == layers[2] { 1 } else if *rl == layers[0] { 2 } else { continue };
            let pass = DomPass {
                direction: light.direction.normalize_or(Vec3::Y).extend(0.0),
                layer_ends_lo: lo,
                layer_ends_hi: hi,
                layers: UVec4::new(4 * (half % 2), settings.layers, 0, 0),
            };
            if let Some(mut m) = depth_mat.and_then(|h| depth_materials.get_mut(&h.0)) {
                m.pass = pass;
            }
            if let Some(mut m) = layer_mat.and_then(|h| layer_materials.get_mut(&h.0)) {
                m.pass = pass;
            }
        }
    }
}

/// Switches the cameras off once their maps are drawn with compiled pipelines.
pub fn settle_rebuilds(
    mut lights: Query<&mut DeepOpacityMaps>,
    mut cameras: Query<&mut Camera>,
    settled: Option<Res<PipelinesSettled>>,
) {
    let ready = settled.is_none_or(|s| s.0.load(Ordering::Relaxed));
    for mut maps in &mut lights {
        if maps.frames_left == 0 || !ready {
            continue;
        }
        maps.frames_left -= 1;
        if maps.frames_left == 0 {
            for &entity in &maps.cameras {
                if let Ok(mut camera) = cameras.get_mut(entity) {
                    camera.is_active = false;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layered_count_interpolates_within_a_layer() {
        let counts = [2.0, 4.0, 8.0];
        let ends = [1.0, 2.0, 4.0];
        assert_eq!(layered_count(-1.0, &counts, &ends), 0.0);
        assert_eq!(layered_count(0.5, &counts, &ends), 1.0);
        assert_eq!(layered_count(1.5, &counts, &ends), 4.0);
        assert_eq!(layered_count(3.0, &counts, &ends), 10.0);
        assert_eq!(layered_count(9.0, &counts, &ends), 14.0);
    }

    #[test]
    fn rebuild_clock_charges_the_time_above_idle() {
        let mut clock = RebuildClock::default();
        for _ in 0..20 {
            assert_eq!(clock.frame(10.0, false), None);
        }
        assert_eq!(clock.frame(10.0, true), None);
        let charged: Vec<_> = [25.0, 14.0, 10.0].iter().map(|&ms| clock.frame(ms, false)).collect();
        assert_eq!(charged, [None, None, Some(19.0)]);
        assert_eq!(clock.frame(10.0, false), None, "idle again");
    }

    #[test]
    fn light_view_sees_the_bounds() {
        let b = HairBounds { min: Vec3::splat(-0.1), max: Vec3::splat(0.1) };
        let (_, _, clip_from_world) = light_view(Vec3::new(0.3, 1.0, 0.2), b);
        for corner in [b.min, b.max, Vec3::new(0.1, -0.1, 0.1)] {
            let c = clip_from_world * corner.extend(1.0);
            assert!(c.x.abs() <= c.w && c.y.abs() <= c.w, "{corner} → {c}");
        }
    }
}
