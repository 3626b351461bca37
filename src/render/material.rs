//! `HairMaterial`: the dual-scattering Bevy material. Its uniform mirrors `shaders/hair/types.wgsl`.

use bevy::mesh::MeshVertexBufferLayoutRef;
use bevy::pbr::{MaterialPipeline, MaterialPipelineKey};
use bevy::prelude::*;
use bevy::render::render_resource::{AsBindGroup, RenderPipelineDescriptor, ShaderType, SpecializedMeshPipelineError};
use bevy::render::storage::ShaderBuffer;
use bevy::shader::ShaderRef;

use super::shaders;
use crate::dual::Terms;
use crate::strands::ribbons::{ATTRIBUTE_HAIR_SIDE_WIDTH, ATTRIBUTE_HAIR_TANGENT};

/// Lights the material shades with (each with its own deep opacity maps).
pub const MAX_LIGHTS: usize = 3;

/// One light as the shader sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq, ShaderType)]
pub struct GpuLight {
    /// World → the light's clip space (deep opacity look-ups; [`super::lights::MapView`]).
    pub clip_from_world: Mat4,
    /// [`super::lights::LightSource::homogeneous`]: (towards the light, 0) or (position, 1).
    pub source: Vec4,
    /// rgb: irradiance, W/m² (directional) or intensity, W/sr (point); w: 1 when the light has deep opacity maps.
    pub power: Vec4,
    /// [`super::lights::MapView::depth_axis`].
    pub depth_axis: Vec4,
    /// xy: [`super::lights::MapView::texel`]; z: [`super::lights::MapView::span`], where the cone's march ends;
    /// w unused.
    pub texel: Vec4,
}

/// The material's uniform block (layout: `HairUniform` in `shaders/hair/types.wgsl`).
#[derive(Clone, Copy, Debug, Default, PartialEq, ShaderType)]
pub struct HairUniform {
    /// α_p (θ_h convention), radians.
    pub lobe_alpha: Vec4,
    /// β_p², radians².
    pub lobe_beta_sq: Vec4,
    /// Chiang's v_p.
    pub chiang_v: Vec4,
    /// Cumulative far ends of layers 1–4, scene units past the first hair.
    pub layer_ends_lo: Vec4,
    /// Cumulative far ends of layers 5–8.
    pub layer_ends_hi: Vec4,
    /// 0 Marschner, 1 Chiang.
    pub model: u32,
    /// Chiang scale tilt, radians.
    pub chiang_tilt: f32,
    /// Forward density factor.
    pub d_f: f32,
    /// Backward density factor.
    pub d_b: f32,
    /// Table samples over θ.
    pub n_theta: u32,
    /// Table samples over φ.
    pub n_phi: u32,
    /// Lights in use (≤ [`MAX_LIGHTS`]).
    pub light_count: u32,
    /// Deep-opacity layers in use (1–8).
    pub dom_layers: u32,
    /// The head sphere: centre, radius; w 0: no head; w −1: a head mesh, which the maps hold (either hides and
    /// shadows the hair).
    pub head: Vec4,
    /// The head's skin albedo, rgb.
    pub skin_albedo: Vec4,
    /// The lights.
    pub lights: [GpuLight; MAX_LIGHTS],
}

/// Shader-def switches of the material.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct HairMaterialKey {
    /// The shading terms.
    pub terms: Terms,
    /// What the fragment shader outputs (radiance, or a debug view for the GPU twin test).
    pub output: MaterialOutput,
    /// Ribbons at the fibres' true width (`HAIR_TRUE_WIDTH`), for cameras that average jittered samples
    /// ([`super::progressive`]); otherwise at least a pixel wide, so one sample never loses thin hair.
    pub true_width: bool,
    /// The cone's deflections spread over the samples, one a sample (`DUAL_CONE_INTERLEAVED`), for cameras
    /// whose averages hold each of them equally often ([`super::progressive::Progressive::interleaves_cone`]).
    pub interleaved_cone: bool,
}

/// What the hair material writes per pixel. The debug views let the twin test recompute each stage on the CPU.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum MaterialOutput {
    /// Radiance, W/(m² sr), RGB.
    #[default]
    Radiance,
    /// A debug view, in two parts because the camera's Rgba16Float target rounds to half precision: the
    /// value rounded to half (`remainder` false), or what that rounding dropped (true). Their sum is the f32.
    Debug {
        /// Which values.
        view: DebugView,
        /// The dropped part instead of the rounded value.
        remainder: bool,
    },
}

/// The values a debug render writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DebugView {
    /// (θ_i, θ_o, φ, n) of light 0, radians and fibres: the shading inputs.
    ShadingInputs,
    /// (world position, n of light 0): the deep-opacity lookup's input and output.
    PositionCount,
    /// (interpolated tangent, 1): the input of `fiber_angles`.
    Tangent,
}

impl Default for HairMaterialKey {
    fn default() -> Self {
        Self {
            terms: super::luts::REALTIME_TERMS,
            output: MaterialOutput::Radiance,
            true_width: false,
            interleaved_cone: false,
        }
    }
}

impl HairMaterialKey {
    /// The WGSL shader defs for this key.
    pub fn shader_defs(&self) -> Vec<&'static str> {
        let mut defs = Vec::new();
        if self.true_width {
            defs.push("HAIR_TRUE_WIDTH");
        }
        if self.terms.local_backscatter {
            defs.push("DUAL_LOCAL_BACKSCATTER");
        }
        if self.terms.global_forward {
            defs.push("DUAL_GLOBAL_FORWARD");
        }
        if self.terms.all_orders {
            defs.push("DUAL_ALL_ORDERS");
        }
        if self.terms.along_cone() {
            defs.push("DUAL_CONE_FORWARD");
            if self.interleaved_cone {
                defs.push("DUAL_CONE_INTERLEAVED");
            }
        }
        if let MaterialOutput::Debug { view, remainder } = self.output {
            defs.push(match view {
                DebugView::ShadingInputs => "HAIR_DEBUG_INPUTS",
                DebugView::PositionCount => "HAIR_DEBUG_POSITION",
                DebugView::Tangent => "HAIR_DEBUG_TANGENT",
            });
            if remainder {
                defs.push("HAIR_DEBUG_REMAINDER");
            }
        }
        defs
    }
}

/// Dual-scattering hair: tables in a storage buffer, deep opacity maps as a depth texture and a counts buffer per light.
#[derive(Asset, TypePath, AsBindGroup, Clone, Debug)]
#[bind_group_data(HairMaterialKey)]
pub struct HairMaterial {
    /// Lobe constants, lights, layers.
    #[uniform(0)]
    pub uniform: HairUniform,
    /// `luts::pack_tables` output.
    #[storage(1, read_only)]
    pub tables: Handle<ShaderBuffer>,
    /// Light 0: nearest hair depth.
    #[texture(2)]
    pub dom_depth_0: Handle<Image>,
    /// Light 0: layer counts (`DeepOpacityMaps::counts`).
    #[storage(3, read_only)]
    pub dom_counts_0: Handle<ShaderBuffer>,
    /// Light 1: nearest hair depth.
    #[texture(4)]
    pub dom_depth_1: Handle<Image>,
    /// Light 1: layer counts.
    #[storage(5, read_only)]
    pub dom_counts_1: Handle<ShaderBuffer>,
    /// Light 2: nearest hair depth.
    #[texture(6)]
    pub dom_depth_2: Handle<Image>,
    /// Light 2: layer counts.
    #[storage(7, read_only)]
    pub dom_counts_2: Handle<ShaderBuffer>,
    /// Shader defs.
    pub key: HairMaterialKey,
}

impl HairMaterial {
    /// Binds light `slot`'s maps (< [`MAX_LIGHTS`]).
    pub fn set_maps(&mut self, slot: usize, depth: Handle<Image>, counts: Handle<ShaderBuffer>) {
        let (d, c) = match slot {
            0 => (&mut self.dom_depth_0, &mut self.dom_counts_0),
            1 => (&mut self.dom_depth_1, &mut self.dom_counts_1),
            _ => (&mut self.dom_depth_2, &mut self.dom_counts_2),
        };
        (*d, *c) = (depth, counts);
    }
}

impl From<&HairMaterial> for HairMaterialKey {
    fn from(m: &HairMaterial) -> Self {
        m.key
    }
}

/// Sets up a hair pipeline: the ribbon vertex layout (position, tangent, side/width at locations 0–2), and no
/// culling (a ribbon faces the camera from either side).
pub fn ribbon_pipeline(
    descriptor: &mut RenderPipelineDescriptor,
    layout: &MeshVertexBufferLayoutRef,
) -> Result<(), SpecializedMeshPipelineError> {
    let vertex_layout = layout.0.get_layout(&[
        Mesh::ATTRIBUTE_POSITION.at_shader_location(0),
        ATTRIBUTE_HAIR_TANGENT.at_shader_location(1),
        ATTRIBUTE_HAIR_SIDE_WIDTH.at_shader_location(2),
    ])?;
    descriptor.vertex.buffers = vec![vertex_layout];
    descriptor.primitive.cull_mode = None;
    Ok(())
}

impl Material for HairMaterial {
    fn vertex_shader() -> ShaderRef {
        shaders::HAIR_MATERIAL.into()
    }

    fn fragment_shader() -> ShaderRef {
        shaders::HAIR_MATERIAL.into()
    }

    /// A depth prepass (cameras with `DepthPrepass`) lets the main pass shade only the front-most hair.
    fn prepass_vertex_shader() -> ShaderRef {
        shaders::HAIR_PREPASS.into()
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
        ribbon_pipeline(descriptor, layout)?;
        let defs = key.bind_group_data.shader_defs();
        descriptor
            .vertex
            .shader_defs
            .extend(defs.iter().copied().map(Into::into));
        if let Some(fragment) = descriptor.fragment.as_mut() {
            fragment.shader_defs.extend(defs.into_iter().map(Into::into));
        }
        Ok(())
    }
}

/// The head: diffuse skin under the hair's lights (`shaders/head_material.wgsl`; twin
/// `head::HeadSphere::skin_radiance`). It reads the hair's uniform (lights, head sphere, albedo).
#[derive(Asset, TypePath, AsBindGroup, Clone, Debug)]
pub struct HeadMaterial {
    /// The hair material's uniform.
    #[uniform(0)]
    pub uniform: HairUniform,
}

impl Material for HeadMaterial {
    fn fragment_shader() -> ShaderRef {
        shaders::HEAD_MATERIAL.into()
    }

    /// Both sides drawn: a file's winding need not be consistent (the depth test still keeps the nearest face).
    fn specialize(
        _pipeline: &MaterialPipeline,
        descriptor: &mut RenderPipelineDescriptor,
        _layout: &MeshVertexBufferLayoutRef,
        _key: MaterialPipelineKey<Self>,
    ) -> Result<(), SpecializedMeshPipelineError> {
        descriptor.primitive.cull_mode = None;
        Ok(())
    }

    fn enable_shadows() -> bool {
        false
    }
}
