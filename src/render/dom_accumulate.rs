//! Deep opacity pass 2 in the render world: a compute pass that runs in each light's pass-1 view, right after
//! its main pass (so pass 1's nearest depth is in the view's main texture), clears the light's counts and
//! dispatches `shaders/deep_opacity_accumulate.wgsl` over every strand segment.

use std::borrow::Cow;

use bevy::core_pipeline::{Core3d, Core3dSystems};
use bevy::prelude::*;
use bevy::render::extract_component::ExtractComponentPlugin;
use bevy::render::render_asset::RenderAssets;
use bevy::render::render_resource::binding_types::{
    storage_buffer_read_only_sized, storage_buffer_sized, texture_2d, uniform_buffer,
};
use bevy::render::render_resource::{
    BindGroupEntries, BindGroupLayoutDescriptor, BindGroupLayoutEntries, CachedComputePipelineId,
    ComputePassDescriptor, ComputePipelineDescriptor, PipelineCache, ShaderStages, TextureSampleType, UniformBuffer,
};
use bevy::render::renderer::{RenderContext, RenderDevice, RenderQueue, ViewQuery};
use bevy::render::storage::GpuShaderBuffer;
use bevy::render::view::ViewTarget;
use bevy::render::{RenderApp, RenderStartup};

use super::deep_opacity::{DomAccumulate, DomPass, SEGMENT_BYTES};
use super::shaders;

/// Invocations per workgroup (`@workgroup_size` of `accumulate`).
const WORKGROUP: u32 = 64;

/// Extracts [`DomAccumulate`] to the light views and runs pass 2 in them.
pub struct DomAccumulatePlugin;

impl Plugin for DomAccumulatePlugin {
    fn build(&self, app: &mut App) {
        app.add_plugins(ExtractComponentPlugin::<DomAccumulate>::default());
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            return;
        };
        render_app
            .add_systems(RenderStartup, init_accumulate_pipeline)
            .add_systems(
                Core3d,
                accumulate_deep_opacity
                    .after(Core3dSystems::MainPass)
                    .before(Core3dSystems::PostProcess),
            );
    }
}

/// The compute pipeline of pass 2 and its bind group layout.
#[derive(Resource)]
pub struct AccumulatePipeline {
    layout: BindGroupLayoutDescriptor,
    pipeline: CachedComputePipelineId,
}

fn init_accumulate_pipeline(mut commands: Commands, cache: Res<PipelineCache>) {
    let layout = BindGroupLayoutDescriptor::new(
        "hair_dom_accumulate",
        &BindGroupLayoutEntries::sequential(
            ShaderStages::COMPUTE,
            (
                uniform_buffer::<DomPass>(false),
                storage_buffer_read_only_sized(false, None),
                texture_2d(TextureSampleType::Float { filterable: false }),
                storage_buffer_sized(false, None),
            ),
        ),
    );
    let pipeline = cache.queue_compute_pipeline(ComputePipelineDescriptor {
        label: Some("hair_dom_accumulate".into()),
        layout: vec![layout.clone()],
        shader: shaders::DOM_ACCUMULATE,
        entry_point: Some(Cow::from("accumulate")),
        ..default()
    });
    commands.insert_resource(AccumulatePipeline { layout, pipeline });
}

/// Pass 2 of the current view, if it is a light's pass-1 view with accumulation on.
#[allow(clippy::too_many_arguments)]
fn accumulate_deep_opacity(
    view: ViewQuery<(&DomAccumulate, &ViewTarget)>,
    pipeline: Res<AccumulatePipeline>,
    cache: Res<PipelineCache>,
    buffers: Res<RenderAssets<GpuShaderBuffer>>,
    device: Res<RenderDevice>,
    queue: Res<RenderQueue>,
    mut ctx: RenderContext,
) {
    let (accumulate, target) = view.into_inner();
    if !accumulate.accumulate {
        return;
    }
    let (Some(compute), Some(segments), Some(counts)) = (
        cache.get_compute_pipeline(pipeline.pipeline),
        buffers.get(&accumulate.segments),
        buffers.get(&accumulate.counts),
    ) else {
        return;
    };
    let mut pass_info = accumulate.pass;
    pass_info.info.z = (segments.buffer.size() / SEGMENT_BYTES) as u32;
    let mut uniform = UniformBuffer::from(pass_info);
    uniform.write_buffer(&device, &queue);
    let bind_group = device.create_bind_group(
        "hair_dom_accumulate",
        &cache.get_bind_group_layout(&pipeline.layout),
        &BindGroupEntries::sequential((
            &uniform,
            segments.buffer.as_entire_binding(),
            target.main_texture_view(),
            counts.buffer.as_entire_binding(),
        )),
    );
    let encoder = ctx.command_encoder();
    encoder.clear_buffer(&counts.buffer, 0, None);
    let mut pass = encoder.begin_compute_pass(&ComputePassDescriptor {
        label: Some("hair_dom_accumulate"),
        timestamp_writes: None,
    });
    pass.set_pipeline(compute);
    pass.set_bind_group(0, &bind_group, &[]);
    pass.dispatch_workgroups(pass_info.info.z.div_ceil(WORKGROUP), 1, 1);
}
