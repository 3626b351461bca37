//! Strands → ribbon geometry for the rasteriser: four vertices per segment (its two ends, sides −1 and +1) and
//! two triangles. The vertices sit on the centre line; the vertex shader moves each by `side × width / 2` along
//! `normalize(cross(tangent, view direction))`, so ribbons face the camera. Each segment has its own vertices
//! and its own direction, so it is drawn and shaded as the straight segment the CPU renderers trace: shared
//! joint vertices turned a segment's far end by the next segment's direction, which on coarse curls (70° a
//! segment) narrowed ribbons and shaded them with the wrong tangent. [`ribbons`] is pure; [`ribbon_mesh`] is
//! the only Bevy-facing part.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::{Indices, Mesh, MeshVertexAttribute, PrimitiveTopology, VertexFormat};
use glam::Vec3;

use super::Strands;

/// Ribbon vertices (struct of arrays, all of the same length) and triangle-list indices.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ribbons {
    /// Centre-line position of the vertex's strand point, scene units.
    pub centers: Vec<Vec3>,
    /// Unit direction of the vertex's segment.
    pub tangents: Vec<Vec3>,
    /// −1 or +1: which edge of the ribbon the vertex is on.
    pub sides: Vec<f32>,
    /// Full ribbon width at the point (2 × radius), scene units.
    pub widths: Vec<f32>,
    /// Arc-length fraction along the strand, 0 at the root, 1 at the tip (unitless).
    pub strand_t: Vec<f32>,
    /// Linear-RGB colour per vertex, when the strands have colour.
    pub colors: Option<Vec<Vec3>>,
    /// Triangle list, counter-clockwise seen from the side `cross(tangent, side axis)` faces.
    pub indices: Vec<u32>,
}

/// Builds ribbons from (validated) strands: `4 × segments` vertices, `6 × segments` indices.
pub fn ribbons(strands: &Strands) -> Ribbons {
    let n = 4 * strands.segment_count();
    let mut r = Ribbons {
        centers: Vec::with_capacity(n),
        tangents: Vec::with_capacity(n),
        widths: Vec::with_capacity(n),
        strand_t: Vec::with_capacity(n),
        sides: [-1.0, 1.0].repeat(n / 2),
        colors: strands.color.as_ref().map(|_| Vec::with_capacity(n)),
        indices: Vec::with_capacity(6 * strands.segment_count()),
    };
    for range in strands.ranges() {
        let pts = &strands.points[range.clone()];
        let total: f32 = pts.windows(2).map(|w| w[0].distance(w[1])).sum();
        let last = (pts.len() - 1) as f32;
        let mut arc = 0.0;
        for k in 0..pts.len() - 1 {
            let length = pts[k].distance(pts[k + 1]);
            let tangent = (pts[k + 1] - pts[k]).normalize_or(Vec3::Y);
            let t = |arc: f32, j: usize| if total > 0.0 { arc / total } else { j as f32 / last };
            let v = r.centers.len() as u32;
            for (j, arc) in [(k, arc), (k + 1, arc + length)] {
                let p = range.start + j;
                r.centers.extend([strands.points[p]; 2]);
                r.tangents.extend([tangent; 2]);
                r.widths.extend([2.0 * strands.radius[p]; 2]);
                r.strand_t.extend([t(arc, j); 2]);
                if let (Some(colors), Some(c)) = (r.colors.as_mut(), strands.color.as_ref()) {
                    colors.extend([c[p]; 2]);
                }
            }
            r.indices.extend([v, v + 1, v + 2, v + 2, v + 1, v + 3]);
            arc += length;
        }
    }
    r
}

/// Vertex attribute: unit segment direction (Float32x3), at shader location chosen by the material.
pub const ATTRIBUTE_HAIR_TANGENT: MeshVertexAttribute =
    MeshVertexAttribute::new("Hair_Tangent", 0x4841_4952_0001, VertexFormat::Float32x3);
/// Vertex attribute: (side ∈ {−1, +1}, full width in scene units) (Float32x2).
pub const ATTRIBUTE_HAIR_SIDE_WIDTH: MeshVertexAttribute =
    MeshVertexAttribute::new("Hair_SideWidth", 0x4841_4952_0002, VertexFormat::Float32x2);

/// Converts ribbons to a Bevy triangle-list mesh: POSITION = centre line, [`ATTRIBUTE_HAIR_TANGENT`],
/// [`ATTRIBUTE_HAIR_SIDE_WIDTH`], UV_0 = (side as 0/1, strand t), COLOR when present, u32 indices.
/// The mesh's AABB covers the centre lines only (ribbons add half a hair width).
pub fn ribbon_mesh(r: &Ribbons, usage: RenderAssetUsages) -> Mesh {
    let mut mesh = Mesh::new(PrimitiveTopology::TriangleList, usage);
    mesh.insert_attribute(
        Mesh::ATTRIBUTE_POSITION,
        r.centers.iter().map(|p| p.to_array()).collect::<Vec<_>>(),
    );
    mesh.insert_attribute(
        ATTRIBUTE_HAIR_TANGENT,
        r.tangents.iter().map(|t| t.to_array()).collect::<Vec<_>>(),
    );
    let side_width: Vec<[f32; 2]> = r.sides.iter().zip(&r.widths).map(|(s, w)| [*s, *w]).collect();
    mesh.insert_attribute(ATTRIBUTE_HAIR_SIDE_WIDTH, side_width);
    let uv: Vec<[f32; 2]> = r
        .sides
        .iter()
        .zip(&r.strand_t)
        .map(|(s, t)| [0.5 + 0.5 * s, *t])
        .collect();
    mesh.insert_attribute(Mesh::ATTRIBUTE_UV_0, uv);
    if let Some(c) = &r.colors {
        mesh.insert_attribute(
            Mesh::ATTRIBUTE_COLOR,
            c.iter().map(|c| c.extend(1.0).to_array()).collect::<Vec<_>>(),
        );
    }
    mesh.insert_indices(Indices::U32(r.indices.clone()));
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strands() -> Strands {
        let a = [Vec3::ZERO, Vec3::X, Vec3::new(3.0, 0.0, 0.0)];
        let b = [Vec3::Y, Vec3::new(0.0, 2.0, 0.0)];
        Strands::from_polylines([&a[..], &b[..]], 0.25)
    }

    /// A bent strand: each segment's four vertices carry its own direction and its two ends, and its two
    /// triangles use only them.
    #[test]
    fn each_segment_has_its_own_vertices_and_direction() {
        let bent = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0)];
        let r = ribbons(&Strands::from_polylines([&bent[..]], 0.1));
        assert_eq!(
            r.tangents.iter().step_by(4).copied().collect::<Vec<_>>(),
            [Vec3::X, Vec3::Y]
        );
        assert!(r.tangents.chunks(4).all(|t| t.iter().all(|&x| x == t[0])));
        assert_eq!(r.centers[4..8], [Vec3::X, Vec3::X, bent[2], bent[2]]);
        for (k, tri) in r.indices.chunks(3).enumerate() {
            assert!(tri.iter().all(|&i| i / 4 == k as u32 / 2), "triangle {k}: {tri:?}");
        }
    }

    #[test]
    fn four_vertices_and_two_triangles_per_segment() {
        let r = ribbons(&strands());
        assert_eq!(r.centers.len(), 12);
        assert_eq!(
            [r.tangents.len(), r.sides.len(), r.widths.len(), r.strand_t.len()],
            [12; 4]
        );
        assert_eq!(r.indices.len(), 6 * 3);
        assert_eq!(&r.indices[12..], &[8, 9, 10, 10, 9, 11]);
        assert!(r.indices.iter().all(|&i| (i as usize) < r.centers.len()));
        assert_eq!(
            (r.sides[0], r.sides[1], r.sides[2], r.widths[0]),
            (-1.0, 1.0, -1.0, 0.5)
        );
        assert_eq!(r.tangents[4], Vec3::X);
        assert_eq!(
            r.strand_t[..8],
            [0.0, 0.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 1.0, 1.0]
        );
        assert_eq!(r.centers[8], Vec3::Y);
        assert_eq!(r.colors, None);
    }

    #[test]
    fn bevy_mesh_has_every_attribute() {
        let mut s = strands();
        s.color = Some(vec![Vec3::ONE; 5]);
        let mesh = ribbon_mesh(&ribbons(&s), RenderAssetUsages::default());
        assert_eq!(mesh.count_vertices(), 12);
        for id in [
            Mesh::ATTRIBUTE_POSITION,
            ATTRIBUTE_HAIR_TANGENT,
            ATTRIBUTE_HAIR_SIDE_WIDTH,
            Mesh::ATTRIBUTE_UV_0,
            Mesh::ATTRIBUTE_COLOR,
        ] {
            assert!(mesh.attribute(id).is_some(), "{}", id.name);
        }
        assert_eq!(mesh.indices().map(|i| i.len()), Some(18));
    }
}
