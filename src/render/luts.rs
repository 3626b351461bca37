//! Dual-scattering tables on the GPU: packing `DualTables` into one storage buffer (the layout
//! `shaders/hair/dual_scattering.wgsl` reads), and live re-baking off the frame when the look changes.

use std::sync::Arc;
use std::time::Instant;

use bevy::asset::RenderAssetUsages;
use bevy::prelude::*;
use bevy::render::storage::ShaderBuffer;
use bevy::tasks::{AsyncComputeTaskPool, Task, block_on, futures_lite::future};

use crate::dual::{DualTables, TableDims, Terms, bake_tables};
use crate::fiber::cross_section::N_LOBES;
use crate::fiber::{Fiber, FiberParams};

/// Rows over θ ahead of the azimuthal tables: a_f, β_f² (channel mean, in x), A_b paper, A_b all orders, Δ_b, σ_b²,
/// the forward deflection density's mean, a_f over all orders, then the intercept at each baked depth.
pub const THETA_ROWS: usize = 8 + crate::dual::intercept::INTERCEPT_DEPTHS.len();

/// The packed buffer: `THETA_ROWS × n_θ` rows, then N_p and N^G_p as `[lobe][θ][φ]`, then the cone's w°_k as
/// `[k − 2][θ][φ]`, one vec4 (rgb, 0) each.
pub fn pack_tables(t: &DualTables) -> Vec<[f32; 4]> {
    let v = |x: Vec3| x.extend(0.0).to_array();
    let grids = 2 * N_LOBES + t.arrival_spread.len();
    let mut out = Vec::with_capacity(THETA_ROWS * t.dims.theta + grids * t.dims.theta * t.dims.phi);
    out.extend(t.a_f.iter().map(|x| v(*x)));
    out.extend(t.beta_f2.iter().map(|x| v(Vec3::splat(x.element_sum() / 3.0))));
    for row in [
        &t.a_b_paper,
        &t.a_b_all_orders,
        &t.delta_b,
        &t.sigma_b2,
        &t.forward_density_mean,
        &t.a_f_all_orders,
    ]
    .into_iter()
    .chain(&t.intercept)
    {
        out.extend(row.iter().map(|x| v(*x)));
    }
    for table in t.azimuthal.iter().chain(&t.azimuthal_global).chain(&t.arrival_spread) {
        out.extend(table.iter().map(|x| v(*x)));
    }
    out
}

/// The packed tables as a storage-buffer asset.
pub fn tables_buffer(t: &DualTables) -> ShaderBuffer {
    let packed = pack_tables(t);
    let bytes: Vec<u8> = packed.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
    ShaderBuffer::new(&bytes, RenderAssetUsages::RENDER_WORLD)
}

/// Per-lobe constants of the fibre the shader needs besides the tables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LobeConstants {
    /// α_p (θ_h convention), radians.
    pub alpha: Vec4,
    /// β_p², radians².
    pub beta2: Vec4,
    /// Chiang's v_p (zero for Marschner).
    pub chiang_v: Vec4,
    /// 0 Marschner, 1 Chiang.
    pub model: u32,
    /// Chiang scale tilt α, radians.
    pub chiang_tilt: f32,
}

impl LobeConstants {
    /// The constants of a fibre.
    pub fn of(fiber: &Fiber) -> Self {
        let shapes = fiber.lobe_shapes();
        let alpha = Vec4::from_array(std::array::from_fn(|p| shapes[p].alpha));
        let beta2 = Vec4::from_array(std::array::from_fn(|p| shapes[p].beta2));
        match fiber {
            Fiber::Marschner(_) => Self {
                alpha,
                beta2,
                chiang_v: Vec4::ZERO,
                model: 0,
                chiang_tilt: 0.0,
            },
            Fiber::Chiang(c) => Self {
                alpha,
                beta2,
                chiang_v: Vec4::from_array(c.v),
                model: 1,
                chiang_tilt: c.alpha,
            },
        }
    }
}

/// The real-time renderer's default terms: the offline default's, with the forward light along the cone through
/// the deep opacity maps ([`Terms::DUAL`]; its deflections interleaved over an accumulating camera's samples).
/// The paper's straight-ray global term ([`Terms::STRAIGHT`]) is the panel's cheaper alternative.
pub const REALTIME_TERMS: Terms = Terms::DUAL;

/// What the artist is editing: the fibre, the shading terms and the table resolution.
#[derive(Resource, Clone, Debug, PartialEq)]
pub struct HairLook {
    /// Fibre parameters (validated before they get here).
    pub fiber: FiberParams,
    /// Which dual-scattering terms are shaded.
    pub terms: Terms,
    /// Table resolution.
    pub dims: TableDims,
}

impl Default for HairLook {
    fn default() -> Self {
        Self {
            fiber: FiberParams::default(),
            terms: REALTIME_TERMS,
            dims: TableDims::default(),
        }
    }
}

/// Bake counters, read by the stats line and the tests.
#[derive(Resource, Debug, Default, Clone, Copy, PartialEq)]
pub struct TableBakes {
    /// Bakes started.
    pub started: u64,
    /// Bakes finished and swapped in.
    pub finished: u64,
    /// Wall time of the last finished bake, milliseconds.
    pub last_ms: f32,
}

/// The newest baked tables (shared with the CPU twin and the UI).
#[derive(Resource, Clone)]
pub struct CurrentTables(pub Arc<DualTables>);

type BakeResult = (FiberParams, TableDims, DualTables, f32);

/// The bake in flight (at most one) and what the last one was started for.
#[derive(Resource, Default)]
pub struct BakeQueue {
    task: Option<Task<BakeResult>>,
    requested: Option<(FiberParams, TableDims)>,
}

/// Starts a bake on the async compute pool when the look's fibre or dims differ from the last request and no
/// bake is running; a change made during a bake is picked up when it finishes, so edits coalesce and the
/// frame never waits.
pub fn start_bake(look: Res<HairLook>, mut queue: ResMut<BakeQueue>, mut bakes: ResMut<TableBakes>) {
    let wanted = (look.fiber.clone(), look.dims);
    if queue.task.is_some() || queue.requested.as_ref() == Some(&wanted) {
        return;
    }
    queue.requested = Some(wanted.clone());
    bakes.started += 1;
    queue.task = Some(AsyncComputeTaskPool::get().spawn(async move {
        let start = Instant::now();
        let tables = bake_tables(&wanted.0, wanted.1);
        (wanted.0, wanted.1, tables, start.elapsed().as_secs_f32() * 1e3)
    }));
}

/// Swaps in a finished bake: `CurrentTables` is replaced and the counters move.
pub fn finish_bake(mut commands: Commands, mut queue: ResMut<BakeQueue>, mut bakes: ResMut<TableBakes>) {
    let Some(task) = queue.task.as_mut() else { return };
    let Some((_, _, tables, ms)) = block_on(future::poll_once(task)) else {
        return;
    };
    queue.task = None;
    bakes.finished += 1;
    bakes.last_ms = ms;
    commands.insert_resource(CurrentTables(Arc::new(tables)));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_layout_matches_the_shader_offsets() {
        let dims = TableDims { theta: 8, phi: 6, h: 8 };
        let t = bake_tables(&FiberParams::default(), dims);
        let packed = pack_tables(&t);
        let spreads = crate::dual::deflection::SPREAD_CROSSINGS - 1;
        assert_eq!(packed.len(), THETA_ROWS * 8 + (2 * N_LOBES + spreads) * 8 * 6);
        // a_f row first, σ_b² the sixth, a_f over all orders the eighth, then the intercept's depths (`ROW_*` in
        // shaders/hair/dual_scattering.wgsl), then N_1 (TT) at its [lobe][θ][φ] offset.
        assert_eq!(packed[3][..3], t.a_f[3].to_array());
        assert_eq!(packed[5 * 8 + 2][..3], t.sigma_b2[2].to_array());
        assert_eq!(packed[7 * 8 + 4][..3], t.a_f_all_orders[4].to_array());
        assert_eq!(packed[(8 + 3) * 8 + 6][..3], t.intercept[3][6].to_array());
        assert_eq!(
            packed[THETA_ROWS * 8 + 8 * 6 + 2 * 6 + 1][..3],
            t.azimuthal[1][2 * 6 + 1].to_array()
        );
        let g = THETA_ROWS * 8 + 4 * 8 * 6;
        assert_eq!(packed[g + 3 * 8 * 6 + 5][..3], t.azimuthal_global[3][5].to_array());
        // w°_3 (the second arrival table, `arrival_base(3)` in shaders/hair/cone.wgsl) at θ node 4, φ node 2.
        let s = g + 4 * 8 * 6;
        assert_eq!(
            packed[s + 8 * 6 + 4 * 6 + 2][..3],
            t.arrival_spread[1][4 * 6 + 2].to_array()
        );
    }
}
