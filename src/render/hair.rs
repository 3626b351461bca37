//! The hair in the Bevy world: spawning the groom (material view plus deep-opacity proxies) and keeping the
//! hair material in step with the tables, the lights and the maps.

use bevy::asset::RenderAssetUsages;
use bevy::ecs::system::SystemParam;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;
use bevy::render::storage::ShaderBuffer;

use super::deep_opacity::{
    DeepOpacityMaps, DeepOpacitySettings, DomDepthMaterial, DomPass, HairBounds, counts_buffer, float_target,
    pass_layer, segments_buffer, spawn_maps,
};
use super::lights::{HairLight, MapView, map_depth};
use super::luts::{CurrentTables, HairLook, LobeConstants, tables_buffer};
use super::material::{GpuLight, HairMaterial, HairMaterialKey, HairUniform, HeadMaterial, MAX_LIGHTS};
use crate::head::{HeadShape, SKIN_ALBEDO};
use crate::strands::Strands;
use crate::strands::ribbons::{ribbon_mesh, ribbons};

/// The hair's material (one groom per app).
#[derive(Resource, Clone)]
pub struct HairMaterialHandle(pub Handle<HairMaterial>);

/// Marks the main-view hair entity.
#[derive(Component)]
pub struct HairGroom;

/// The groom as loaded and the assets drawn from it: the ribbons and the segments deep-opacity pass 2 walks,
/// both of the strands [`StrandDetail`] keeps.
#[derive(Resource, Clone)]
pub struct HairGeometry {
    /// Every strand of the groom.
    pub strands: std::sync::Arc<Strands>,
    /// The ribbon mesh.
    pub mesh: Handle<Mesh>,
    /// The segments buffer.
    pub segments: Handle<ShaderBuffer>,
    /// Strands and segments drawn now.
    pub drawn: (usize, usize),
}

/// Strand level of detail: every `step`-th strand is drawn, `step`× as wide, so the hair keeps its coverage
/// (1: every strand).
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct StrandDetail {
    /// Keep every `step`-th strand.
    pub step: usize,
}

impl Default for StrandDetail {
    fn default() -> Self {
        Self { step: 1 }
    }
}

/// Redraws the groom's ribbons and segments at a new [`StrandDetail`] (same asset handles, so the material,
/// the maps and the progressive camera see a modified mesh: the maps rebuild, accumulation restarts).
pub fn apply_strand_detail(
    detail: Res<StrandDetail>,
    geometry: Option<ResMut<HairGeometry>>,
    mut assets: HairAssets,
    mut bounds: Option<ResMut<HairBounds>>,
) -> Result {
    let Some(mut geometry) = geometry.filter(|_| detail.is_changed() && !detail.is_added()) else {
        return Ok(());
    };
    let strands = geometry.strands.level_of_detail(detail.step);
    assets.meshes.insert(
        &geometry.mesh,
        ribbon_mesh(&ribbons(&strands), RenderAssetUsages::RENDER_WORLD),
    )?;
    assets.buffers.insert(&geometry.segments, segments_buffer(&strands))?;
    geometry.drawn = (strands.strand_count(), strands.segment_count());
    if let Some(b) = bounds.as_mut() {
        // The drawn strands' bounds: a change of them draws every light's maps again.
        let (min, max) = strands.bounds();
        **b = HairBounds { min, max };
    }
    Ok(())
}

/// The asset collections spawning a groom writes to.
#[derive(SystemParam)]
pub struct HairAssets<'w> {
    /// Meshes (the ribbons).
    pub meshes: ResMut<'w, Assets<Mesh>>,
    /// Images (the deep opacity maps).
    pub images: ResMut<'w, Assets<Image>>,
    /// Hair materials.
    pub hair: ResMut<'w, Assets<HairMaterial>>,
    /// Pass-1 materials.
    pub depth: ResMut<'w, Assets<DomDepthMaterial>>,
    /// Storage buffers (the segments and the deep-opacity counts).
    pub buffers: ResMut<'w, Assets<ShaderBuffer>>,
}

/// Spawns a groom with its lights: the hair mesh with [`HairMaterial`], and for each shadow-casting light
/// (at most [`MAX_LIGHTS`]) its deep opacity maps, cameras and proxies. Returns the hair entity.
pub fn spawn_hair(
    commands: &mut Commands,
    assets: &mut HairAssets,
    strands: &Strands,
    lights: &[HairLight],
    settings: &DeepOpacitySettings,
) -> Entity {
    let (min, max) = strands.bounds();
    commands.insert_resource(HairBounds { min, max });
    let mesh = assets
        .meshes
        .add(ribbon_mesh(&ribbons(strands), RenderAssetUsages::RENDER_WORLD));
    let segments = assets.buffers.add(segments_buffer(strands));
    commands.insert_resource(HairGeometry {
        strands: std::sync::Arc::new(strands.clone()),
        mesh: mesh.clone(),
        segments: segments.clone(),
        drawn: (strands.strand_count(), strands.segment_count()),
    });
    let (placeholder, no_counts) = (
        assets.images.add(float_target(1, 1)),
        assets.buffers.add(counts_buffer(1)),
    );
    let mut material = HairMaterial {
        uniform: HairUniform::default(),
        tables: Handle::default(),
        dom_depth_0: placeholder.clone(),
        dom_counts_0: no_counts.clone(),
        dom_depth_1: placeholder.clone(),
        dom_counts_1: no_counts.clone(),
        dom_depth_2: placeholder,
        dom_counts_2: no_counts,
        key: HairMaterialKey::default(),
    };
    if lights.len() > MAX_LIGHTS {
        warn!(
            "{} lights: the real-time renderer draws the first {MAX_LIGHTS}, the others are left out",
            lights.len()
        );
    }
    for (slot, light) in lights.iter().take(MAX_LIGHTS).enumerate() {
        let mut entity = commands.spawn(light.clone());
        if light.deep_opacity {
            let maps = spawn_maps(
                entity.commands_mut(),
                (&mut assets.images, &mut assets.buffers, &mut assets.depth),
                (&mesh, &segments),
                slot,
                settings,
            );
            material.set_maps(slot, maps.depth.clone(), maps.counts.clone());
            entity.insert(maps);
        }
    }
    let handle = assets.hair.add(material);
    commands.insert_resource(HairMaterialHandle(handle.clone()));
    commands
        .spawn((Mesh3d(mesh), MeshMaterial3d(handle), HairGroom, Visibility::default()))
        .id()
}

/// The head under the hair and its material (spawned with it, when the scene has one).
#[derive(Resource, Clone)]
pub struct HeadDrawn {
    /// The head.
    pub head: HeadShape,
    /// Its skin material (the hair's uniform, kept in step by [`update_material`]).
    pub material: Handle<HeadMaterial>,
}

/// Spawns the head: its triangles as skin ([`HeadMaterial`]) in the main view, which hides the hair behind it.
/// A sphere shadows the hair through the hair material's uniform (tested analytically); a mesh is also drawn
/// into every light slot's pass 1 ([`DomDepthMaterial`] with `head`), and the hair tests its shadow in the maps.
pub fn spawn_head(
    commands: &mut Commands,
    assets: &mut HairAssets,
    skins: &mut Assets<HeadMaterial>,
    head: &HeadShape,
) {
    let surface = head.surface();
    let mesh = assets.meshes.add(
        Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::RENDER_WORLD)
            .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, surface.positions.clone())
            .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, surface.normals_or_smooth())
            .with_inserted_indices(Indices::U32(surface.indices.unwrap_or_default())),
    );
    let material = skins.add(HeadMaterial {
        uniform: HairUniform::default(),
    });
    commands.spawn((Mesh3d(mesh.clone()), MeshMaterial3d(material.clone())));
    if let HeadShape::Mesh(_) = head {
        for slot in 0..MAX_LIGHTS {
            let depth = assets.depth.add(DomDepthMaterial {
                pass: DomPass::default(),
                head: true,
            });
            commands.spawn((Mesh3d(mesh.clone()), MeshMaterial3d(depth), pass_layer(slot)));
        }
    }
    commands.insert_resource(HeadDrawn {
        head: head.clone(),
        material,
    });
}

/// The material's uniform for the current tables, lights and their maps' views (`depth`: the maps' depth,
/// [`map_depth`]).
pub fn hair_uniform(
    tables: &crate::dual::DualTables,
    lights: &[(HairLight, Option<MapView>)],
    settings: &DeepOpacitySettings,
    depth: f32,
    head: Option<&HeadShape>,
) -> HairUniform {
    let lobes = LobeConstants::of(&tables.fiber);
    let (lo, hi) = settings.ends(depth);
    let mut gpu = [GpuLight::default(); MAX_LIGHTS];
    for (g, (light, view)) in gpu.iter_mut().zip(lights) {
        *g = GpuLight {
            clip_from_world: view.map_or(Mat4::IDENTITY, |v| v.clip_from_world),
            source: light.source.homogeneous(),
            power: light.power.extend(if view.is_some() { 1.0 } else { 0.0 }),
            depth_axis: view.map_or(Vec4::ZERO, |v| v.depth_axis),
            texel: view
                .map_or(Vec2::ONE, |v| v.texel)
                .extend(view.map_or(0.0, |v| v.span))
                .extend(0.0),
        };
    }
    HairUniform {
        lobe_alpha: lobes.alpha,
        lobe_beta_sq: lobes.beta2,
        chiang_v: lobes.chiang_v,
        layer_ends_lo: lo,
        layer_ends_hi: hi,
        model: lobes.model,
        chiang_tilt: lobes.chiang_tilt,
        d_f: tables.d_f,
        d_b: tables.d_b,
        n_theta: tables.dims.theta as u32,
        n_phi: tables.dims.phi as u32,
        light_count: lights.len().min(MAX_LIGHTS) as u32,
        dom_layers: settings.layers,
        head: match head {
            None => Vec4::ZERO,
            Some(HeadShape::Sphere(s)) => s.centre.extend(s.radius),
            Some(HeadShape::Mesh(_)) => Vec4::new(0.0, 0.0, 0.0, -1.0),
        },
        skin_albedo: SKIN_ALBEDO.extend(1.0),
        lights: gpu,
    }
}

/// Writes the hair material when the tables, lights, maps, settings, terms or ribbon width (true width when a
/// camera averages jittered samples) changed (compared first, so an unchanged material is never marked
/// modified).
#[allow(clippy::too_many_arguments)]
pub fn update_material(
    handle: Option<Res<HairMaterialHandle>>,
    tables: Option<Res<CurrentTables>>,
    look: Res<HairLook>,
    settings: Res<DeepOpacitySettings>,
    bounds: Option<Res<HairBounds>>,
    lights: Query<(&HairLight, Option<&DeepOpacityMaps>)>,
    cameras: Query<&super::progressive::Progressive>,
    head: Option<Res<HeadDrawn>>,
    mut materials: ResMut<Assets<HairMaterial>>,
    mut head_materials: ResMut<Assets<HeadMaterial>>,
    mut buffers: ResMut<Assets<ShaderBuffer>>,
) {
    let (Some(handle), Some(tables)) = (handle, tables) else {
        return;
    };
    let mut slots: Vec<(usize, HairLight, Option<MapView>)> = lights
        .iter()
        .map(|(l, m)| (m.map_or(usize::MAX, |m| m.slot), l.clone(), m.map(|m| m.view)))
        .collect();
    slots.sort_by_key(|s| s.0);
    let list: Vec<(HairLight, Option<MapView>)> = slots.into_iter().map(|(_, l, v)| (l, v)).collect();
    let depth = bounds.map_or(1.0, |b| map_depth(*b));
    let uniform = hair_uniform(&tables.0, &list, &settings, depth, head.as_ref().map(|h| &h.head));
    if let Some(h) = &head
        && head_materials.get(&h.material).is_some_and(|m| m.uniform != uniform)
        && let Some(mut m) = head_materials.get_mut(&h.material)
    {
        m.uniform = uniform;
    }
    let Some(current) = materials.get(&handle.0) else {
        return;
    };
    let key = HairMaterialKey {
        terms: look.terms,
        true_width: cameras.iter().any(|p| p.target > 1),
        interleaved_cone: !cameras.is_empty() && cameras.iter().all(super::progressive::Progressive::interleaves_cone),
        ..current.key
    };
    let new_tables = tables.is_changed() || current.tables == Handle::default();
    if current.uniform == uniform && current.key == key && !new_tables {
        return;
    }
    let tables_handle = if new_tables {
        buffers.add(tables_buffer(&tables.0))
    } else {
        current.tables.clone()
    };
    if let Some(mut m) = materials.get_mut(&handle.0) {
        m.uniform = uniform;
        m.key = key;
        m.tables = tables_handle;
    }
}
