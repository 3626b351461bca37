//! Bevy glue of the real-time renderer: the dual-scattering material, deep opacity maps, live tables and
//! headless capture. [`LookPlugin`] holds the render-free logic (bakes, rebuild decisions, material updates)
//! and runs under `MinimalPlugins`; [`HairRenderPlugin`] adds the materials and the render-world hooks.

pub mod bench;
pub mod deep_opacity;
pub mod dom_accumulate;
pub mod dom_twin;
pub mod hair;
pub mod headless;
pub mod lights;
pub mod luts;
pub mod material;
pub mod progressive;
pub mod session;
pub mod shaders;

use std::sync::atomic::Ordering;

use bevy::asset::AssetApp;
use bevy::prelude::*;
use bevy::render::render_resource::PipelineCache;
use bevy::render::storage::ShaderBuffer;
use bevy::render::{Render, RenderApp, RenderSystems};

use deep_opacity::{
    DeepOpacityRebuilds, DeepOpacitySettings, DomDepthMaterial, PipelinesSettled, request_rebuilds, settle_rebuilds,
    time_rebuilds,
};
use luts::{BakeQueue, HairLook, TableBakes, finish_bake, start_bake};
use material::{HairMaterial, HeadMaterial};

/// The ordered stages of the per-frame hair logic (in `Update`).
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub enum HairSystems {
    /// Start and collect table bakes.
    Bake,
    /// Decide deep-opacity rebuilds and switch their cameras.
    DeepOpacity,
    /// Write the hair material from the current tables, lights and maps.
    Material,
}

/// Render-free hair logic: table bakes off the frame, deep-opacity rebuild decisions, material updates.
pub struct LookPlugin;

fn init_asset_once<A: Asset>(app: &mut App) {
    if !app.world().contains_resource::<Assets<A>>() {
        app.init_asset::<A>();
    }
}

impl Plugin for LookPlugin {
    fn build(&self, app: &mut App) {
        init_asset_once::<HairMaterial>(app);
        init_asset_once::<DomDepthMaterial>(app);
        init_asset_once::<HeadMaterial>(app);
        init_asset_once::<ShaderBuffer>(app);
        init_asset_once::<Image>(app);
        init_asset_once::<Mesh>(app);
        app.init_resource::<HairLook>()
            .init_resource::<TableBakes>()
            .init_resource::<BakeQueue>()
            .init_resource::<DeepOpacitySettings>()
            .init_resource::<DeepOpacityRebuilds>()
            .init_resource::<hair::StrandDetail>()
            .configure_sets(
                Update,
                (HairSystems::Bake, HairSystems::DeepOpacity, HairSystems::Material).chain(),
            )
            .add_systems(Update, (start_bake, finish_bake).chain().in_set(HairSystems::Bake))
            .add_systems(Update, hair::apply_strand_detail.in_set(HairSystems::Bake))
            .add_systems(
                Update,
                (settle_rebuilds, request_rebuilds, time_rebuilds)
                    .chain()
                    .in_set(HairSystems::DeepOpacity)
                    .run_if(resource_exists::<deep_opacity::HairBounds>),
            )
            .add_systems(Update, hair::update_material.in_set(HairSystems::Material))
            .add_systems(Update, progressive::advance_samples.after(HairSystems::Material));
    }
}

/// The materials and shaders, and the render-world report of pipeline compilation.
pub struct HairRenderPlugin;

impl Plugin for HairRenderPlugin {
    fn build(&self, app: &mut App) {
        shaders::register(app);
        app.add_plugins((
            MaterialPlugin::<HairMaterial>::default(),
            MaterialPlugin::<DomDepthMaterial>::default(),
            MaterialPlugin::<HeadMaterial>::default(),
            dom_accumulate::DomAccumulatePlugin,
            progressive::ProgressivePlugin,
            LookPlugin,
        ));
        let settled = PipelinesSettled::default();
        app.insert_resource(settled.clone());
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            return;
        };
        render_app
            .insert_resource(settled)
            .add_systems(Render, report_pipelines.in_set(RenderSystems::Cleanup));
    }
}

/// Tells the main world whether any pipeline is still compiling.
fn report_pipelines(cache: Res<PipelineCache>, settled: Res<PipelinesSettled>) {
    settled
        .0
        .store(cache.waiting_pipelines().next().is_none(), Ordering::Relaxed);
}
