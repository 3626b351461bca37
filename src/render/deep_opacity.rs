//! Deep opacity maps (Yuksel & Keyser 2008) per shadow-casting light (how each sees the hair: `render::lights`):
//! pass 1, a Bevy camera, draws the hair's nearest depth from the light (depth-tested) and, when the head is a
//! mesh, the head's nearest depth beside it (R and G of one target, both blended by minimum); pass 2, a
//! compute pass run right after it in the same view (`render::dom_accumulate`), walks every strand segment
//! over the map and adds its expected
//! fibre crossings, and their position in the layer, into the layer its depth falls in (fixed-point atomic
//! sums in a storage buffer). A rasterised additive pass 2 shaded and blended every hair fragment, which on
//! lavapipe cost three times the early-depth-tested pass 1. The maps are rebuilt only when the light, the hair or the settings change: the
//! camera is switched on for the frames it takes, then off, and [`DeepOpacityRebuilds`] counts the rebuilds.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use bevy::asset::RenderAssetUsages;
use bevy::camera::visibility::RenderLayers;
use bevy::camera::{Hdr, RenderTarget, ScalingMode};
use bevy::core_pipeline::tonemapping::{DebandDither, Tonemapping};
use bevy::mesh::MeshVertexBufferLayoutRef;
use bevy::pbr::{MaterialPipeline, MaterialPipelineKey};
use bevy::prelude::*;
use bevy::render::extract_component::ExtractComponent;
use bevy::render::render_resource::{
    AsBindGroup, BlendComponent, BlendFactor, BlendOperation, BlendState, CompareFunction, RenderPipelineDescriptor,
    ShaderType, SpecializedMeshPipelineError, TextureFormat, TextureUsages,
};
use bevy::render::storage::ShaderBuffer;
use bevy::shader::ShaderRef;

use super::lights::{HairLight, LightSource, MapProjection, MapView, light_view};
use super::material::ribbon_pipeline;
use super::shaders;

/// Most layers the maps hold.
pub const MAX_LAYERS: usize = 8;
/// u32 words per texel in the counts buffer: each layer's count, each layer's moment (Σ crossings × position
/// in the layer, which places the layer's hair within it: `render::dom_twin::layered_count`), then the
/// texel's overlap (Σ crossings × the share of the texel the fibre covers: `dual::shading` reads the crossings
/// as binomial with it).
pub const TEXEL_WORDS: usize = 2 * MAX_LAYERS + 1;
/// Largest map side the GPU draws: the counts buffer ([`TEXEL_WORDS`] u32 a texel) is one storage binding, and
/// 128 MiB is the binding size every WebGPU device allows (1400² texels × 68 bytes = 127 MiB).
pub const MAX_GPU_RESOLUTION: u32 = 1400;
/// Fixed-point scale of the accumulated counts (`COUNT_SCALE` in `shaders/hair/types.wgsl`): 1/4096 of a
/// fibre resolution, up to a million fibres a layer.
pub const COUNT_SCALE: f32 = 4096.0;
/// Depth written where no hair (or no head mesh) is: past every layer (fits Rgba16Float).
pub const NO_HAIR_DEPTH: f32 = 1.0e4;
/// A head mesh shadows a point when its nearest depth in the point's texel is this many texels in front of it
/// (`HEAD_BIAS_TEXELS` in `shaders/hair/types.wgsl`): roots on the scalp, within a texel's depth of the surface
/// where it slopes, stay lit.
pub const HEAD_BIAS_TEXELS: f32 = 2.0;
/// Frames the cameras stay on once the render world has reported, after a frame's draw, that no pipeline was
/// waiting (lavapipe compiles pipelines asynchronously; a pass drawn before its pipeline exists draws
/// nothing). One: with warm pipelines the maps after one frame equal those after two (`tests/gpu_twin.rs`).
const SETTLE_FRAMES: u32 = 1;

/// Deep-opacity settings (the UI edits these; a change rebuilds every light's maps).
#[derive(Resource, Clone, Debug, PartialEq, Reflect)]
pub struct DeepOpacitySettings {
    /// Layers in use, 1–8 (default 8: pass 2 counts each segment into one layer whatever their number, so more
    /// layers cost only the shading's look-up; against traced shadow rays on the 24 suite scenes the worst
    /// bias is 13.3 points with 1 layer, 9.5 with 4 and 7.8 with 8, which puts 17 scenes within 3: README).
    pub layers: u32,
    /// Whether the layers span the hair: each twice as deep as the one before, the last ending at the depth
    /// of the light's view box (the hair's bounding-sphere diameter), so no point lies past the last layer;
    /// otherwise the fixed `layer_ends`. With fixed ends of 2–20 mm, every point deeper than 20 mm read its
    /// texel's whole column, fibres behind it included: back-lit suite scenes came out 42–69 % darker than
    /// traced shadow rays, against 1–13 % with the span (`hair-lookdev suite --methods dual dual-maps`).
    pub span_hair: bool,
    /// Cumulative far end of each layer past the first hair, scene units (increasing), when not `span_hair`.
    pub layer_ends: [f32; MAX_LAYERS],
    /// Map resolution, texels per side.
    pub resolution: u32,
}

impl Default for DeepOpacitySettings {
    /// Eight layers spanning the hair, 512² maps (the fixed ends, if chosen: 2, 5, 10, 20 mm … past the first
    /// hair, growing as the paper's).
    fn default() -> Self {
        Self {
            layers: 8,
            span_hair: true,
            layer_ends: [0.002, 0.005, 0.01, 0.02, 0.03, 0.045, 0.065, 0.09],
            resolution: 512,
        }
    }
}

impl DeepOpacitySettings {
    /// Smallest gap between consecutive layer ends, scene units (0.1 mm).
    pub const MIN_LAYER_GAP: f32 = 1e-4;

    /// Sets layer `k`'s far end (scene units past the first hair), clamped above the previous end, and pushes
    /// later ends up so that the ends keep increasing (the passes rely on it).
    pub fn set_layer_end(&mut self, k: usize, end: f32) {
        let floor = if k == 0 { 0.0 } else { self.layer_ends[k - 1] } + Self::MIN_LAYER_GAP;
        self.layer_ends[k] = if end.is_finite() { end.max(floor) } else { floor };
        for j in k + 1..MAX_LAYERS {
            self.layer_ends[j] = self.layer_ends[j].max(self.layer_ends[j - 1] + Self::MIN_LAYER_GAP);
        }
    }

    /// The layer ends in use for maps `depth` deep (scene units): with `span_hair`, end_k = depth (2^(k+1) − 1)
    /// / (2^L − 1) for the L layers in use (later ones past the last, unused); else the fixed ends.
    pub fn resolved_ends(&self, depth: f32) -> [f32; MAX_LAYERS] {
        if !self.span_hair {
            return self.layer_ends;
        }
        let l = self.layers.clamp(1, MAX_LAYERS as u32) as usize;
        let full = ((1u32 << l) - 1) as f32;
        let depth = depth.max(MAX_LAYERS as f32 * Self::MIN_LAYER_GAP);
        std::array::from_fn(|k| {
            if k < l {
                depth * ((1u32 << (k + 1)) - 1) as f32 / full
            } else {
                depth + (k + 1 - l) as f32 * Self::MIN_LAYER_GAP
            }
        })
    }

    /// The resolved ends 1–4 and 5–8 as the shaders take them.
    pub fn ends(&self, depth: f32) -> (Vec4, Vec4) {
        let e = self.resolved_ends(depth);
        (Vec4::new(e[0], e[1], e[2], e[3]), Vec4::new(e[4], e[5], e[6], e[7]))
    }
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
pub fn time_rebuilds(
    time: Res<Time<Real>>,
    maps: Query<&DeepOpacityMaps>,
    mut rebuilds: ResMut<DeepOpacityRebuilds>,
    mut clock: Local<RebuildClock>,
) {
    let started = maps.iter().any(|m| m.frames_left == SETTLE_FRAMES);
    if let Some(ms) = clock.frame(time.delta_secs() * 1e3, started) {
        rebuilds.last_ms = ms;
    }
}

/// Set by the render world when no pipeline is waiting to compile.
#[derive(Resource, Clone, Default)]
pub struct PipelinesSettled(pub Arc<AtomicBool>);

/// The deep opacity maps of one light and the camera that draws them.
#[derive(Component, Clone, Debug)]
pub struct DeepOpacityMaps {
    /// Slot in the hair material (below `material::MAX_LIGHTS`).
    pub slot: usize,
    /// Nearest hair depth (R of an Rgba16Float texture).
    pub depth: Handle<Image>,
    /// Layer counts and moments: [`TEXEL_WORDS`] u32 per texel, row-major, fixed point ([`COUNT_SCALE`]).
    pub counts: Handle<ShaderBuffer>,
    /// How the maps see the hair (set at each rebuild).
    pub view: MapView,
    /// The camera of pass 1 (pass 2 runs in its view).
    pub camera: Entity,
    /// Frames left to keep the camera on.
    pub frames_left: u32,
}

/// On a light's pass-1 camera: what pass 2 (the compute pass in the same view) needs. `accumulate` off draws
/// pass 1 alone (the benchmark's plain depth pass).
#[derive(Component, ExtractComponent, Clone, Debug)]
pub struct DomAccumulate {
    /// The pass uniform.
    pub pass: DomPass,
    /// Strand segments, two `vec4`s each: (p0, r0), (p1, r1) ([`segments_buffer`]).
    pub segments: Handle<ShaderBuffer>,
    /// The light's counts ([`DeepOpacityMaps::counts`]).
    pub counts: Handle<ShaderBuffer>,
    /// Whether pass 2 runs after pass 1.
    pub accumulate: bool,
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
    /// World → the light's clip space ([`MapView::clip_from_world`]).
    pub clip_from_world: Mat4,
    /// [`MapView::depth_axis`].
    pub depth_axis: Vec4,
    /// xy: [`MapView::texel`]; zw unused.
    pub texel: Vec4,
    /// Layer ends 1–4.
    pub layer_ends_lo: Vec4,
    /// Layer ends 5–8.
    pub layer_ends_hi: Vec4,
    /// x: layers in use, y: map resolution, z: segments (set by pass 2 from its segments buffer).
    pub info: UVec4,
}

/// Pass 1 material: writes the hair's depth along the light direction into R, or with `head` a head mesh's into
/// G (`shaders/head_depth.wgsl`, with no depth test or write, so it hides no hair from pass 1).
#[derive(Asset, TypePath, AsBindGroup, Clone, Debug)]
#[bind_group_data(DomDepthKey)]
pub struct DomDepthMaterial {
    /// Pass uniform.
    #[uniform(0)]
    pub pass: DomPass,
    /// Whether it draws a head mesh rather than the hair's ribbons.
    pub head: bool,
}

/// Which of the two a [`DomDepthMaterial`] draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct DomDepthKey {
    /// A head mesh.
    pub head: bool,
}

impl From<&DomDepthMaterial> for DomDepthKey {
    fn from(m: &DomDepthMaterial) -> Self {
        Self { head: m.head }
    }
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
        key: MaterialPipelineKey<Self>,
    ) -> Result<(), SpecializedMeshPipelineError> {
        if key.bind_group_data.head {
            descriptor.vertex.shader = shaders::HEAD_DEPTH;
            descriptor.vertex.buffers = vec![layout.0.get_layout(&[Mesh::ATTRIBUTE_POSITION.at_shader_location(0)])?];
            descriptor.primitive.cull_mode = None;
            if let Some(fragment) = descriptor.fragment.as_mut() {
                fragment.shader = shaders::HEAD_DEPTH;
            }
            if let Some(depth) = descriptor.depth_stencil.as_mut() {
                depth.depth_write_enabled = Some(false);
                depth.depth_compare = Some(CompareFunction::Always);
            }
        } else {
            ribbon_pipeline(descriptor, layout)?;
        }
        blend_by_minimum(descriptor);
        Ok(())
    }
}

/// Pass 1 keeps the per-channel minimum of what is drawn, so the hair (R) and a head mesh (G) each keep their
/// nearest depth whatever the order (each writes [`NO_HAIR_DEPTH`] into the other's channel).
fn blend_by_minimum(descriptor: &mut RenderPipelineDescriptor) {
    let min = BlendComponent {
        src_factor: BlendFactor::One,
        dst_factor: BlendFactor::One,
        operation: BlendOperation::Min,
    };
    let targets = descriptor
        .fragment
        .iter_mut()
        .flat_map(|f| f.targets.iter_mut().flatten());
    targets.for_each(|t| t.blend = Some(BlendState { color: min, alpha: min }));
}

/// Bytes of one segment in [`segments_buffer`].
pub const SEGMENT_BYTES: u64 = 32;

/// The segments pass 2 walks: two `vec4`s per strand segment, (p0, r0) and (p1, r1), scene units.
pub fn segments_buffer(strands: &crate::strands::Strands) -> ShaderBuffer {
    let bytes: Vec<u8> = strands
        .segments()
        .flat_map(|(_, i)| [i, i + 1])
        .flat_map(|j| strands.points[j].extend(strands.radius[j]).to_array())
        .flat_map(f32::to_le_bytes)
        .collect();
    ShaderBuffer::new(&bytes, RenderAssetUsages::RENDER_WORLD)
}

/// A zeroed counts buffer for a `resolution`² map.
pub fn counts_buffer(resolution: u32) -> ShaderBuffer {
    ShaderBuffer::with_size(
        (resolution * resolution) as usize * TEXEL_WORDS * 4,
        RenderAssetUsages::RENDER_WORLD,
    )
}

/// An Rgba16Float render target that materials can sample.
pub fn float_target(width: u32, height: u32) -> Image {
    let mut image = Image::new_target_texture(width, height, TextureFormat::Rgba16Float, None);
    image.texture_descriptor.usage |= TextureUsages::COPY_SRC | TextureUsages::TEXTURE_BINDING;
    image
}

/// Render layer of light `slot`'s pass 1 (its hair proxy and camera).
pub fn pass_layer(slot: usize) -> RenderLayers {
    RenderLayers::layer(1 + slot)
}

/// Spawns a light's maps: the depth image, the counts buffer, the camera (with pass 2's [`DomAccumulate`])
/// and the hair proxy it draws.
pub fn spawn_maps(
    commands: &mut Commands,
    (images, buffers, depth_materials): (
        &mut Assets<Image>,
        &mut Assets<ShaderBuffer>,
        &mut Assets<DomDepthMaterial>,
    ),
    hair: (&Handle<Mesh>, &Handle<ShaderBuffer>),
    slot: usize,
    settings: &DeepOpacitySettings,
) -> DeepOpacityMaps {
    let r = settings.resolution;
    let depth = images.add(float_target(r, r));
    let counts = buffers.add(counts_buffer(r));
    let camera = commands
        .spawn((
            (
                Camera3d::default(),
                Hdr,
                Msaa::Off,
                Tonemapping::None,
                DebandDither::Disabled,
            ),
            Camera {
                order: -10 + slot as isize,
                is_active: false,
                clear_color: ClearColorConfig::Custom(Color::linear_rgba(NO_HAIR_DEPTH, NO_HAIR_DEPTH, 0.0, 1.0)),
                ..default()
            },
            RenderTarget::Image(depth.clone().into()),
            Projection::Orthographic(OrthographicProjection::default_3d()),
            pass_layer(slot),
            DomAccumulate {
                pass: DomPass::default(),
                segments: hair.1.clone(),
                counts: counts.clone(),
                accumulate: true,
            },
        ))
        .id();
    let material = depth_materials.add(DomDepthMaterial {
        pass: DomPass::default(),
        head: false,
    });
    commands.spawn((Mesh3d(hair.0.clone()), MeshMaterial3d(material), pass_layer(slot)));
    DeepOpacityMaps {
        slot,
        depth,
        counts,
        view: light_view(
            LightSource::Directional(Vec3::Y),
            HairBounds {
                min: Vec3::ZERO,
                max: Vec3::ONE,
            },
            1,
        ),
        camera,
        frames_left: 0,
    }
}

/// Rebuilds the maps of lights that moved (or of every light when the hair or the settings changed): aims
/// the camera, writes the pass uniforms, switches the camera on and counts one rebuild per change.
#[allow(clippy::too_many_arguments)]
pub fn request_rebuilds(
    mut lights: Query<(Ref<HairLight>, &mut DeepOpacityMaps)>,
    settings: Res<DeepOpacitySettings>,
    bounds: Res<HairBounds>,
    mut cameras: Query<(&mut Camera, &mut Transform, &mut Projection, &mut DomAccumulate)>,
    mut depth_materials: ResMut<Assets<DomDepthMaterial>>,
    proxies: Query<(&MeshMaterial3d<DomDepthMaterial>, &RenderLayers)>,
    mut rebuilds: ResMut<DeepOpacityRebuilds>,
) {
    let global = settings.is_changed() || bounds.is_changed();
    for (light, mut maps) in &mut lights {
        if !(global || light.is_changed()) || !light.deep_opacity {
            continue;
        }
        rebuilds.count += 1;
        let view = light_view(light.source, *bounds, settings.resolution);
        maps.view = view;
        maps.frames_left = SETTLE_FRAMES;
        let (lo, hi) = settings.ends(view.span);
        let pass = DomPass {
            clip_from_world: view.clip_from_world,
            depth_axis: view.depth_axis,
            texel: view.texel.extend(0.0).extend(0.0),
            layer_ends_lo: lo,
            layer_ends_hi: hi,
            info: UVec4::new(settings.layers, settings.resolution, 0, 0),
        };
        if let Ok((mut camera, mut t, mut projection, mut accumulate)) = cameras.get_mut(maps.camera) {
            camera.is_active = true;
            *t = view.transform;
            *projection = match view.projection {
                MapProjection::Orthographic { side } => Projection::Orthographic(OrthographicProjection {
                    scaling_mode: ScalingMode::Fixed {
                        width: side,
                        height: side,
                    },
                    near: 0.0,
                    far: 4.0 * side,
                    ..OrthographicProjection::default_3d()
                }),
                MapProjection::Perspective { fov, near } => Projection::Perspective(PerspectiveProjection {
                    fov,
                    aspect_ratio: 1.0,
                    near,
                    ..default()
                }),
            };
            accumulate.pass = pass;
        }
        for (material, layer) in &proxies {
            if *layer == pass_layer(maps.slot)
                && let Some(mut m) = depth_materials.get_mut(&material.0)
            {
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
        if maps.frames_left == 0
            && let Ok(mut camera) = cameras.get_mut(maps.camera)
        {
            camera.is_active = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spanning_layers_double_and_end_at_the_depth() {
        let s = DeepOpacitySettings {
            layers: 4,
            ..DeepOpacitySettings::default()
        };
        let e = s.resolved_ends(0.3);
        for (got, want) in e.iter().zip([0.02, 0.06, 0.14, 0.3]) {
            assert!((got - want).abs() < 1e-6, "{e:?}");
        }
        assert!(e.windows(2).all(|w| w[1] > w[0]), "{e:?}");
        // The default 8: layer k is 2^k / 255 of the depth deep, the last ending at it.
        let e = DeepOpacitySettings::default().resolved_ends(0.3);
        for (k, got) in e.iter().enumerate() {
            let want = 0.3 * ((1u32 << (k + 1)) - 1) as f32 / 255.0;
            assert!((got - want).abs() < 1e-6, "{e:?}");
        }
        let fixed = DeepOpacitySettings { span_hair: false, ..s };
        assert_eq!(fixed.resolved_ends(0.3), fixed.layer_ends);
    }

    #[test]
    fn layer_ends_stay_increasing() {
        let mut s = DeepOpacitySettings::default();
        s.set_layer_end(1, 0.05);
        assert!(s.layer_ends.windows(2).all(|w| w[1] > w[0]), "{:?}", s.layer_ends);
        assert_eq!(s.layer_ends[1], 0.05);
        s.set_layer_end(2, 0.001);
        assert!((s.layer_ends[2] - (0.05 + DeepOpacitySettings::MIN_LAYER_GAP)).abs() < 1e-7);
        s.set_layer_end(0, f32::NAN);
        assert_eq!(s.layer_ends[0], DeepOpacitySettings::MIN_LAYER_GAP);
    }

    #[test]
    fn rebuild_clock_charges_the_time_above_idle() {
        let mut clock = RebuildClock::default();
        for _ in 0..20 {
            assert_eq!(clock.frame(10.0, false), None);
        }
        assert_eq!(clock.frame(10.0, true), None);
        // The charged frames take 15, 7.5, … ms above the idle 10 ms; the last returns their sum.
        let extra: Vec<f32> = (0..CHARGED_FRAMES).map(|k| 15.0 / (k + 1) as f32).collect();
        let charged: Vec<_> = extra.iter().map(|&e| clock.frame(10.0 + e, false)).collect();
        let mut expected = vec![None; extra.len() - 1];
        expected.push(Some(extra.iter().sum::<f32>()));
        assert_eq!(charged, expected);
        assert_eq!(clock.frame(10.0, false), None, "idle again");
    }
}
