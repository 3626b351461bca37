//! Progressive accumulation: what each pixel of the path tracer integrates, every fibre in the pixel's footprint
//! at its true width, reached by averaging frames.
//!
//! While anything changes (look, lights, camera, groom, deep-opacity maps, pipelines still compiling) a frame is
//! one sample. Once nothing changes, each frame draws the hair again with the camera's projection shifted by a
//! sub-pixel offset (Halton 2, 3) and ribbons at their true width (thin hair covers the pixel centre in the
//! share of offsets its width covers), and a compute pass in the camera's view adds the frame to a running sum
//! and writes the mean. After [`Progressive::target`] samples the image has converged: the hair is hidden (the
//! frame no longer draws it) and the pass writes the stored mean again, so an idle frame costs no hair drawing.

use std::borrow::Cow;

use bevy::asset::AssetEvent;
use bevy::asset::RenderAssetUsages;
use bevy::camera::{CameraMainTextureUsages, CameraUpdateSystems};
use bevy::core_pipeline::{Core3d, Core3dSystems};
use bevy::prelude::*;
use bevy::render::camera::TemporalJitter;
use bevy::render::extract_component::{ExtractComponent, ExtractComponentPlugin};
use bevy::render::render_asset::RenderAssets;
use bevy::render::render_resource::binding_types::{
    storage_buffer_sized, texture_2d, texture_storage_2d, uniform_buffer,
};
use bevy::render::render_resource::{
    BindGroupEntries, BindGroupLayoutDescriptor, BindGroupLayoutEntries, CachedComputePipelineId,
    ComputePassDescriptor, ComputePipelineDescriptor, PipelineCache, ShaderStages, ShaderType, StorageTextureAccess,
    TextureFormat, TextureSampleType, TextureUsages, UniformBuffer,
};
use bevy::render::renderer::{RenderContext, RenderDevice, RenderQueue, ViewQuery};
use bevy::render::storage::{GpuShaderBuffer, ShaderBuffer};
use bevy::render::view::ViewTarget;
use bevy::render::{RenderApp, RenderStartup};

use super::deep_opacity::{DeepOpacityMaps, PipelinesSettled};
use super::hair::HairGroom;
use super::luts::CurrentTables;
use super::material::HairMaterial;
use super::shaders;
use crate::dual::neighbours::CONE_DEFLECTIONS;

/// Samples a converged image averages in the window and in `hair-lookdev render` unless told otherwise.
pub const DEFAULT_SAMPLES: u32 = 64;

/// On a hair camera: how many samples its image averages and how many it holds now.
#[derive(Component, ExtractComponent, Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progressive {
    /// Samples of a converged image; 1 draws one sample at the pixel centres (no jitter).
    pub target: u32,
    /// Samples in the mean after this frame (0 before the first frame).
    pub samples: u32,
    /// Whether this frame draws the hair and adds a sample (false once converged).
    pub adding: bool,
}

impl Progressive {
    /// A camera that converges after `target` samples (at least 1).
    pub fn new(target: u32) -> Self {
        Self {
            target: target.max(1),
            samples: 0,
            adding: true,
        }
    }

    /// Whether the image holds all its samples.
    pub fn converged(&self) -> bool {
        self.samples >= self.target
    }

    /// Whether the image's samples take the cone's deflections one a sample (`DUAL_CONE_INTERLEAVED`): when a
    /// converged image holds each of the [`CONE_DEFLECTIONS`] equally often, each over sub-pixel offsets that
    /// cover the pixel (a deflection is held for [`CONE_DEFLECTIONS`] consecutive frames and all have come round
    /// after their square: the target a multiple of that), so it equals the full quadrature's at one deflection's
    /// march per sample. A frame in between gives the four pixels of each 2×2 block a different deflection.
    pub fn interleaves_cone(&self) -> bool {
        self.target.is_multiple_of((CONE_DEFLECTIONS * CONE_DEFLECTIONS) as u32)
    }

    /// Sub-pixel offset of sample `k` (1-based) in [−0.5, 0.5)²: the Halton (2, 3) point, none for a
    /// single-sample camera.
    pub fn jitter(&self, k: u32) -> Vec2 {
        if self.target <= 1 {
            return Vec2::ZERO;
        }
        Vec2::new(radical_inverse(k, 2), radical_inverse(k, 3)) - 0.5
    }
}

/// The cone deflection a fragment at `pixel` takes in frame `frame` when samples interleave them
/// ([`Progressive::interleaves_cone`]; twin of `cone_deflections` in `shaders/hair/cone.wgsl`): held for
/// [`CONE_DEFLECTIONS`] frames, cycling through all over their square, and in a 2×2 block every other one of
/// the quadrature, so that each frame's block takes two on the light's side and two on the far side.
pub fn interleaved_deflection(pixel: UVec2, frame: u32) -> usize {
    let n = CONE_DEFLECTIONS as u32;
    ((frame / n + 2 * ((pixel.x & 1) + 2 * (pixel.y & 1))) % n) as usize
}

/// A progressive camera's running sum of its samples: RGBA f32 per pixel of its target, row-major from the top
/// (the mean is the sum over [`Progressive::samples`]); the Reference view reads it back.
#[derive(Component, ExtractComponent, Clone, Debug)]
pub struct SampleSums {
    /// Target size, pixels.
    pub size: UVec2,
    /// The sums.
    pub buffer: Handle<ShaderBuffer>,
}

/// What a camera needs to average jittered samples: [`Progressive`], its jitter, and a main texture the
/// accumulation pass can write.
pub fn progressive_camera(samples: u32) -> impl Bundle {
    (
        Progressive::new(samples),
        TemporalJitter::default(),
        CameraMainTextureUsages::default().with(TextureUsages::STORAGE_BINDING),
    )
}

/// The radical inverse of `k` in `base`: its digits mirrored about the point, in [0, 1).
fn radical_inverse(mut k: u32, base: u32) -> f32 {
    let (mut value, mut scale) = (0.0f32, 1.0 / base as f32);
    while k > 0 {
        value += (k % base) as f32 * scale;
        k /= base;
        scale /= base as f32;
    }
    value
}

/// Restarts, advances or holds every progressive camera, sets its jitter, and hides the hair once all have
/// converged. A restart comes from a modified hair material (tables, lights, maps, settings, terms), a modified
/// mesh, a moved or re-projected camera, maps being drawn, or pipelines still compiling; and from new tables in
/// the frame they land (the material's event reaches this system a frame later, when an image of the old look
/// could already count as converged) or hair waiting for its first tables (an image without its look).
#[allow(clippy::type_complexity)]
pub fn advance_samples(
    mut material_events: MessageReader<AssetEvent<HairMaterial>>,
    mut mesh_events: MessageReader<AssetEvent<Mesh>>,
    tables: Option<Res<CurrentTables>>,
    settled: Option<Res<PipelinesSettled>>,
    maps: Query<&DeepOpacityMaps>,
    mut cameras: Query<(
        &mut Progressive,
        Option<&mut TemporalJitter>,
        Ref<Transform>,
        Option<Ref<Projection>>,
    )>,
    mut hair: Query<&mut Visibility, With<HairGroom>>,
) {
    let new_tables = tables.map_or(!hair.is_empty(), |t| t.is_changed());
    let edited = material_events.read().count() > 0 || mesh_events.read().count() > 0 || new_tables;
    let compiling = settled.is_some_and(|s| !s.0.load(std::sync::atomic::Ordering::Relaxed));
    let drawing_maps = maps.iter().any(|m| m.frames_left > 0);
    let mut any_adding = false;
    for (mut p, jitter, transform, projection) in &mut cameras {
        let moved = transform.is_changed() || projection.is_some_and(|p| p.is_changed());
        let restart = edited || compiling || drawing_maps || moved || p.samples == 0;
        let next = if restart { 1 } else { (p.samples + 1).min(p.target) };
        let adding = restart || next != p.samples;
        let offset = p.jitter(next);
        p.set_if_neq(Progressive {
            target: p.target,
            samples: next,
            adding,
        });
        if let Some(mut j) = jitter
            && j.offset != offset
        {
            j.offset = offset;
        }
        any_adding |= adding;
    }
    let shown = if any_adding || cameras.is_empty() {
        Visibility::Inherited
    } else {
        Visibility::Hidden
    };
    for mut v in &mut hair {
        v.set_if_neq(shown);
    }
}

/// The accumulation pass in the render world.
pub struct ProgressivePlugin;

impl Plugin for ProgressivePlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins((
            ExtractComponentPlugin::<Progressive>::default(),
            ExtractComponentPlugin::<SampleSums>::default(),
        ))
        .add_systems(PostUpdate, size_sample_sums.after(CameraUpdateSystems));
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            return;
        };
        render_app.add_systems(RenderStartup, init_pipeline).add_systems(
            Core3d,
            accumulate_samples
                .after(Core3dSystems::MainPass)
                .before(Core3dSystems::PostProcess),
        );
    }
}

/// Mirrors `Accumulate` in `shaders/progressive_accumulate.wgsl`.
#[derive(Clone, Copy, Debug, Default, ShaderType)]
struct AccumulateInfo {
    /// Width, height, samples after this frame, 1 when this frame adds a sample.
    info: UVec4,
}

/// The compute pipeline and its bind group layout.
#[derive(Resource)]
struct AccumulatePipeline {
    layout: BindGroupLayoutDescriptor,
    pipeline: CachedComputePipelineId,
}

fn init_pipeline(mut commands: Commands, cache: Res<PipelineCache>) {
    let layout = BindGroupLayoutDescriptor::new(
        "hair_progressive",
        &BindGroupLayoutEntries::sequential(
            ShaderStages::COMPUTE,
            (
                uniform_buffer::<AccumulateInfo>(false),
                texture_2d(TextureSampleType::Float { filterable: false }),
                storage_buffer_sized(false, None),
                texture_storage_2d(TextureFormat::Rgba16Float, StorageTextureAccess::WriteOnly),
            ),
        ),
    );
    let pipeline = cache.queue_compute_pipeline(ComputePipelineDescriptor {
        label: Some("hair_progressive".into()),
        layout: vec![layout.clone()],
        shader: shaders::PROGRESSIVE,
        entry_point: Some(Cow::from("accumulate")),
        ..default()
    });
    commands.insert_resource(AccumulatePipeline { layout, pipeline });
}

/// Gives each progressive camera a sum buffer of its target's size (a new one, zeroed, when the size changes).
/// It lives in the main world so that it can be read back ([`SampleSums`]).
fn size_sample_sums(
    mut commands: Commands,
    mut buffers: ResMut<Assets<ShaderBuffer>>,
    mut cameras: Query<(Entity, &Camera, Option<&SampleSums>, &mut Progressive)>,
) {
    for (entity, camera, sums, mut progressive) in &mut cameras {
        let Some(size) = camera.physical_target_size() else {
            continue;
        };
        if sums.is_some_and(|s| s.size == size) {
            continue;
        }
        let bytes = (size.x as usize * size.y as usize * 16).max(16);
        let buffer = buffers.add(ShaderBuffer::with_size(bytes, RenderAssetUsages::RENDER_WORLD));
        commands.entity(entity).insert(SampleSums { size, buffer });
        // A new, zeroed sum: the next frame starts from its first sample (not a mean of nothing).
        progressive.samples = 0;
    }
}

/// Adds the view's frame to its sum and writes the mean as the view's image (HDR views only).
fn accumulate_samples(
    view: ViewQuery<(&Progressive, &ViewTarget, &SampleSums)>,
    pipeline: Res<AccumulatePipeline>,
    cache: Res<PipelineCache>,
    buffers: Res<RenderAssets<GpuShaderBuffer>>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    mut ctx: RenderContext,
) {
    let (progressive, target, sums) = view.into_inner();
    let (Some(compute), Some(buffer)) = (cache.get_compute_pipeline(pipeline.pipeline), buffers.get(&sums.buffer))
    else {
        return;
    };
    let texture = target.main_texture();
    let size = sums.size;
    if target.main_texture_format() != TextureFormat::Rgba16Float
        || progressive.samples == 0
        || UVec2::new(texture.width(), texture.height()) != size
    {
        return;
    }
    let mut uniform = UniformBuffer::from(AccumulateInfo {
        info: UVec4::new(size.x, size.y, progressive.samples, progressive.adding as u32),
    });
    uniform.write_buffer(&device, &queue);
    let post = target.post_process_write();
    let bind_group = device.create_bind_group(
        "hair_progressive",
        &cache.get_bind_group_layout(&pipeline.layout),
        &BindGroupEntries::sequential((
            &uniform,
            post.source,
            buffer.buffer.as_entire_binding(),
            post.destination,
        )),
    );
    let mut pass = ctx.command_encoder().begin_compute_pass(&ComputePassDescriptor {
        label: Some("hair_progressive"),
        timestamp_writes: None,
    });
    pass.set_pipeline(compute);
    pass.set_bind_group(0, &bind_group, &[]);
    pass.dispatch_workgroups(size.x.div_ceil(8), size.y.div_ceil(8), 1);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dual::neighbours::deflection;
    use std::f32::consts::FRAC_PI_2;

    /// Over a converged image's samples, from any first frame, each pixel takes every deflection equally often
    /// and each over offsets in all four quarters of the pixel's width; within a frame a 2×2 block takes four
    /// different ones, two from each side of the circle.
    #[test]
    fn interleaved_deflections_share_the_samples_evenly() {
        let p = Progressive::new(64);
        assert!(
            p.interleaves_cone() && !Progressive::new(63).interleaves_cone() && !Progressive::new(8).interleaves_cone()
        );
        for first in [0u32, 1, 5, 14, u32::MAX - 20] {
            for pixel in [UVec2::new(0, 0), UVec2::new(7, 2), UVec2::new(3, 9)] {
                let mut quarters = [[0u32; 4]; CONE_DEFLECTIONS];
                for k in 1..=p.target {
                    let d = interleaved_deflection(pixel, first.wrapping_add(k - 1));
                    let quarter = ((p.jitter(k).x + 0.5) * 4.0) as usize;
                    quarters[d][quarter] += 1;
                }
                for (d, q) in quarters.iter().enumerate() {
                    let share = p.target / CONE_DEFLECTIONS as u32;
                    assert_eq!(q.iter().sum::<u32>(), share, "deflection {d} from frame {first}");
                    assert!(q.iter().all(|&n| n > 0), "deflection {d} from frame {first}: {q:?}");
                }
            }
            let mut block: Vec<usize> = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .map(|(x, y)| interleaved_deflection(UVec2::new(x, y), first))
                .into();
            let far = block.iter().filter(|&&d| deflection(d).abs() > FRAC_PI_2).count();
            block.sort();
            block.dedup();
            assert!(
                block.len() == 4 && far == 2,
                "a 2×2 block: {block:?}, {far} on the far side"
            );
        }
    }

    #[test]
    fn halton_offsets_cover_the_pixel_evenly() {
        let p = Progressive::new(64);
        let offsets: Vec<Vec2> = (1..=64).map(|k| p.jitter(k)).collect();
        assert!(offsets.iter().all(|o| o.abs().max_element() <= 0.5));
        // Every quarter of the pixel gets a quarter of the samples (±2), and the mean is near the centre.
        for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
            let n = offsets.iter().filter(|o| o.x * sx >= 0.0 && o.y * sy >= 0.0).count();
            assert!((14..=18).contains(&n), "quadrant ({sx}, {sy}): {n}");
        }
        let mean = offsets.iter().sum::<Vec2>() / 64.0;
        assert!(mean.length() < 0.02, "{mean}");
        assert_eq!(Progressive::new(1).jitter(1), Vec2::ZERO);
    }
}
