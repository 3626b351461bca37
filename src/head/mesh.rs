//! A head given as triangles (a glTF file's meshes): ray queries through a bounding-volume hierarchy over the
//! triangles, and the smooth normal where a ray meets it (the skin's shading normal).

use glam::Vec3;
use thiserror::Error;

use crate::strands::gltf::TriMesh;
use crate::strands::point_bounds;

/// Triangles per leaf at most.
const LEAF_TRIANGLES: usize = 4;

/// Why triangles cannot be a head.
#[derive(Debug, Error, PartialEq)]
pub enum HeadMeshError {
    /// No triangle at all.
    #[error("the head file has no triangles")]
    NoTriangles,
    /// A triangle names a vertex the mesh does not have.
    #[error("mesh {mesh} has {vertices} vertices; a triangle names vertex {index}")]
    BadIndex {
        /// Which mesh of the file.
        mesh: usize,
        /// Its vertex count.
        vertices: usize,
        /// The index out of range.
        index: u32,
    },
    /// The normals are not one per vertex.
    #[error("mesh {mesh} has {vertices} vertices and {normals} normals")]
    NormalCount {
        /// Which mesh of the file.
        mesh: usize,
        /// Its vertex count.
        vertices: usize,
        /// Its normal count.
        normals: usize,
    },
    /// A vertex is NaN or infinite.
    #[error("vertex {vertex} of mesh {mesh} is not finite")]
    NotFinite {
        /// Which mesh of the file.
        mesh: usize,
        /// Which vertex of it.
        vertex: usize,
    },
}

/// Opaque triangles, scene units, with unit vertex normals (the file's, or smooth ones) and a BVH.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadMesh {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    nodes: Vec<Node>,
}

/// A BVH node: its box and either `count` triangles from `first` (a leaf) or two children at `first` and
/// `first + 1` (`count` 0).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Node {
    min: Vec3,
    max: Vec3,
    first: u32,
    count: u32,
}

/// Where a ray meets the mesh: distance along it and the interpolated unit normal there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshHit {
    /// Distance along the (unit) ray direction.
    pub t: f32,
    /// Unit shading normal.
    pub normal: Vec3,
}

impl HeadMesh {
    /// Joins a file's triangle meshes into one head.
    pub fn new(meshes: &[TriMesh]) -> Result<Self, HeadMeshError> {
        let (mut positions, mut normals, mut triangles) = (Vec::new(), Vec::new(), Vec::new());
        for (m, mesh) in meshes.iter().enumerate() {
            if let Some(vertex) = mesh.positions.iter().position(|p| !p.is_finite()) {
                return Err(HeadMeshError::NotFinite { mesh: m, vertex });
            }
            let base = positions.len() as u32;
            let corners: Vec<u32> = match &mesh.indices {
                Some(i) => i.clone(),
                None => (0..mesh.positions.len() as u32).collect(),
            };
            let vertices = mesh.positions.len();
            if let Some(&index) = corners.iter().find(|&&i| i as usize >= vertices) {
                return Err(HeadMeshError::BadIndex {
                    mesh: m,
                    vertices,
                    index,
                });
            }
            if let Some(normals) = mesh.normals.as_ref().map(Vec::len).filter(|&n| n != vertices) {
                return Err(HeadMeshError::NormalCount {
                    mesh: m,
                    vertices,
                    normals,
                });
            }
            triangles.extend(corners.chunks_exact(3).map(|t| [t[0] + base, t[1] + base, t[2] + base]));
            positions.extend_from_slice(&mesh.positions);
            // A zero normal (given so, or a vertex with no area around it) takes the smooth one, else any unit
            // vector, so no renderer normalises zero.
            let smooth = mesh.smooth_normals();
            let given = mesh.normals.as_ref().unwrap_or(&smooth);
            let unit = |n: Vec3, fallback: Vec3| if n == Vec3::ZERO { fallback } else { n };
            normals.extend(given.iter().zip(&smooth).map(|(&g, &s)| unit(g, unit(s, Vec3::Y))));
        }
        if triangles.is_empty() {
            return Err(HeadMeshError::NoTriangles);
        }
        let mut head = Self {
            positions,
            normals,
            triangles,
            nodes: Vec::new(),
        };
        head.build();
        Ok(head)
    }

    /// Vertex positions, scene units.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Unit vertex normals.
    pub fn normals(&self) -> &[Vec3] {
        &self.normals
    }

    /// Triangles as vertex indices.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The box around every vertex: (minimum, maximum) corner.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        (self.nodes[0].min, self.nodes[0].max)
    }

    fn corners(&self, t: usize) -> [Vec3; 3] {
        self.triangles[t].map(|i| self.positions[i as usize])
    }

    /// Builds the hierarchy by median splits of the triangles' centroids along each box's longest axis.
    fn build(&mut self) {
        let centroid = |t: &[u32; 3]| t.iter().map(|&i| self.positions[i as usize]).sum::<Vec3>() / 3.0;
        let mut order: Vec<(Vec3, [u32; 3])> = self.triangles.iter().map(|t| (centroid(t), *t)).collect();
        let mut nodes = vec![self.node_over(&order, 0)];
        let mut pending = vec![0usize];
        while let Some(n) = pending.pop() {
            let Node { first, count, .. } = nodes[n];
            let (first, count) = (first as usize, count as usize);
            if count <= LEAF_TRIANGLES {
                continue;
            }
            let span = nodes[n].max - nodes[n].min;
            let axis = span.max_position();
            let half = count / 2;
            order[first..first + count].select_nth_unstable_by(half, |a, b| a.0[axis].total_cmp(&b.0[axis]));
            let children = nodes.len() as u32;
            nodes.push(self.node_over(&order[first..first + half], first));
            nodes.push(self.node_over(&order[first + half..first + count], first + half));
            nodes[n] = Node {
                first: children,
                count: 0,
                ..nodes[n]
            };
            pending.extend([children as usize, children as usize + 1]);
        }
        self.triangles = order.into_iter().map(|(_, t)| t).collect();
        self.nodes = nodes;
    }

    /// A leaf over `tris`, which start at index `first` of the final triangle order.
    fn node_over(&self, tris: &[(Vec3, [u32; 3])], first: usize) -> Node {
        let (min, max) = point_bounds(tris.iter().flat_map(|(_, t)| t.map(|i| self.positions[i as usize])));
        Node {
            min,
            max,
            first: first as u32,
            count: tris.len() as u32,
        }
    }

    /// The nearest triangle along unit `dir` from `origin` with t in (0, `max`), either side facing.
    pub fn hit(&self, origin: Vec3, dir: Vec3, max: f32) -> Option<MeshHit> {
        let inv = dir.recip();
        let mut best: Option<(f32, usize, f32, f32)> = None;
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let node = self.nodes[n];
            let limit = best.map_or(max, |b| b.0);
            if !box_entered(node.min, node.max, origin, inv, limit) {
                continue;
            }
            if node.count == 0 {
                stack.extend([node.first as usize, node.first as usize + 1]);
                continue;
            }
            for t in node.first as usize..(node.first + node.count) as usize {
                if let Some((d, u, v)) = triangle_hit(self.corners(t), origin, dir)
                    && d < best.map_or(max, |b| b.0)
                {
                    best = Some((d, t, u, v));
                }
            }
        }
        best.map(|(t, tri, u, v)| {
            let [a, b, c] = self.triangles[tri].map(|i| self.normals[i as usize]);
            let [p0, p1, p2] = self.corners(tri);
            let face = (p1 - p0).cross(p2 - p0).normalize_or(Vec3::Y);
            MeshHit {
                t,
                normal: ((1.0 - u - v) * a + u * b + v * c).normalize_or(face),
            }
        })
    }
}

/// Whether the ray (`inv` = 1 / direction) enters the box before `max` (slab test).
fn box_entered(min: Vec3, max: Vec3, origin: Vec3, inv: Vec3, limit: f32) -> bool {
    let (a, b) = ((min - origin) * inv, (max - origin) * inv);
    let near = a.min(b).max_element().max(0.0);
    let far = a.max(b).min_element().min(limit);
    near <= far
}

/// Möller–Trumbore: (t > 0, barycentric u, v) where the ray meets the triangle, either side facing.
fn triangle_hit([p0, p1, p2]: [Vec3; 3], origin: Vec3, dir: Vec3) -> Option<(f32, f32, f32)> {
    let (e1, e2) = (p1 - p0, p2 - p0);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let s = (origin - p0) / det;
    let u = s.dot(p);
    let q = s.cross(e1);
    let v = dir.dot(q);
    let t = e2.dot(q);
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 1e-7).then_some((t, u, v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::head::HeadSphere;

    fn unit_sphere(radius: f32, rings: u32, segments: u32) -> TriMesh {
        HeadSphere {
            centre: Vec3::ZERO,
            radius,
        }
        .tessellated(rings, segments)
    }

    #[test]
    fn rays_meet_a_tessellated_sphere_near_the_sphere() {
        let head = HeadMesh::new(&[unit_sphere(0.5, 48, 96)]).unwrap();
        let (lo, hi) = head.bounds();
        assert!((lo + 0.5).abs().max_element() < 1e-3 && (hi - 0.5).abs().max_element() < 1e-3);
        let mut state = 7u32;
        let mut random = || {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            (state >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        };
        let mut met = 0;
        for _ in 0..500 {
            let origin = Vec3::new(random(), random(), random()).normalize() * 2.0;
            let target = Vec3::new(random(), random(), random()) * 0.6;
            let dir = (target - origin).normalize();
            // The analytic sphere: b = o·d, t = −b − √(b² − |o|² + r²).
            let b = origin.dot(dir);
            let disc = b * b - origin.length_squared() + 0.25;
            let hit = head.hit(origin, dir, f32::INFINITY);
            if disc > 0.01 {
                let t = -b - disc.sqrt();
                let h = hit.expect("a ray well inside the silhouette meets the mesh");
                assert!((h.t - t).abs() < 2e-3, "t {} against {t}", h.t);
                let normal = (origin + t * dir) / 0.5;
                assert!(h.normal.dot(normal) > 0.999, "normal {:?} against {normal:?}", h.normal);
                assert!(head.hit(origin, dir, 0.99 * t).is_none(), "nothing before the surface");
                met += 1;
            } else if disc < -0.01 {
                assert!(hit.is_none(), "a ray well outside the silhouette misses");
            }
        }
        assert!(met > 100, "{met} rays met the sphere");
        // From inside, a ray meets the far side.
        let inside = head.hit(Vec3::ZERO, Vec3::X, f32::INFINITY).unwrap();
        assert!((inside.t - 0.5).abs() < 2e-3);
    }

    #[test]
    fn meshes_without_triangles_or_with_bad_vertices_are_refused_and_zero_normals_mended() {
        assert_eq!(HeadMesh::new(&[]), Err(HeadMeshError::NoTriangles));
        let mut sphere = unit_sphere(1.0, 4, 8);
        sphere.positions[5].y = f32::NAN;
        assert_eq!(
            HeadMesh::new(&[unit_sphere(1.0, 4, 8), sphere]),
            Err(HeadMeshError::NotFinite { mesh: 1, vertex: 5 })
        );
        // Zero normals in a file become the smooth ones.
        let mut unnormal = unit_sphere(1.0, 8, 16);
        unnormal.normals = Some(vec![Vec3::ZERO; unnormal.positions.len()]);
        let head = HeadMesh::new(&[unnormal]).unwrap();
        assert!(head.normals().iter().all(|n| (n.length() - 1.0).abs() < 1e-4));
        let mut stray = unit_sphere(1.0, 4, 8);
        stray.indices.as_mut().unwrap()[7] = 99;
        assert_eq!(
            HeadMesh::new(&[stray]),
            Err(HeadMeshError::BadIndex {
                mesh: 0,
                vertices: 45,
                index: 99
            })
        );
    }
}
