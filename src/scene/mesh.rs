//! Triangle meshes in object space: the built-in sphere, cube and plane, and
//! OBJ files through tobj. Counter-clockwise triangles seen from outside.

use glam::{DMat4, DVec3, Vec3};
use std::f32::consts::PI;
use std::path::Path;

#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
}
const _: () = assert!(size_of::<Vertex>() == 32);

/// Axis-aligned bounds in f64.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: DVec3,
    pub max: DVec3,
}

impl Aabb {
    pub fn center(&self) -> DVec3 {
        (self.min + self.max) * 0.5
    }
    pub fn half_extent(&self) -> DVec3 {
        (self.max - self.min) * 0.5
    }
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }
    /// Bounds of the eight transformed corners.
    pub fn transformed(&self, m: &DMat4) -> Aabb {
        let mut min = DVec3::splat(f64::INFINITY);
        let mut max = DVec3::splat(f64::NEG_INFINITY);
        for i in 0..8 {
            let c = DVec3::new(
                if i & 1 == 0 { self.min.x } else { self.max.x },
                if i & 2 == 0 { self.min.y } else { self.max.y },
                if i & 4 == 0 { self.min.z } else { self.max.z },
            );
            let p = m.transform_point3(c);
            min = min.min(p);
            max = max.max(p);
        }
        Aabb { min, max }
    }
    /// Distance from `p` to the nearest point of the box (0 inside).
    pub fn distance_to(&self, p: DVec3) -> f64 {
        (self.min - p).max(p - self.max).max(DVec3::ZERO).length()
    }
    /// Distance from `p` to the farthest corner.
    pub fn farthest_distance(&self, p: DVec3) -> f64 {
        (self.min - p).abs().max((self.max - p).abs()).length()
    }
}

#[derive(Debug, Clone)]
pub struct Mesh {
    /// What it was made from ("sphere", or the OBJ's path), for messages.
    pub source: String,
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    pub bounds: Aabb,
    /// Coarser levels of detail, finest first (src/scene/lod.rs); none for
    /// the cube and the plane, which are exact as they are.
    pub lods: Vec<LodLevel>,
}

/// One coarser level of detail of a mesh (src/scene/lod.rs builds them):
/// its own vertices (only those it uses) and triangles.
#[derive(Debug, Clone)]
pub struct LodLevel {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    /// How far its surface may lie from level 0's, in mesh units.
    pub error: f64,
}

/// How far (relative to a mesh's bounding diagonal) a vertex may lie off its
/// plane for the mesh to count as flat (`Mesh::flat_plane`).
pub const PLANE_TOLERANCE: f64 = 1e-5;

impl Mesh {
    /// The plane of a flat mesh in its own space, as (unit normal, a point on
    /// it): the normal is the area-weighted sum of its triangles' (Newell),
    /// facing where most triangles face. Err: how far the farthest vertex lies
    /// off it relative to the mesh's diagonal (infinite with no area at all).
    pub fn flat_plane(&self) -> Result<(DVec3, DVec3), f64> {
        let p = |i: u32| Vec3::from_array(self.vertices[i as usize].position).as_dvec3();
        let mut sum = DVec3::ZERO;
        for t in self.indices.chunks_exact(3) {
            sum += (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0]));
        }
        let n = sum.normalize_or_zero();
        if n == DVec3::ZERO || self.vertices.is_empty() {
            return Err(f64::INFINITY);
        }
        // The vertices' mean lies in the plane of a flat mesh (the box's
        // centre need not).
        let centre = self
            .vertices
            .iter()
            .map(|v| Vec3::from_array(v.position).as_dvec3())
            .sum::<DVec3>()
            / self.vertices.len() as f64;
        let extent = (self.bounds.max - self.bounds.min).length().max(1e-300);
        let off = self
            .vertices
            .iter()
            .map(|v| (Vec3::from_array(v.position).as_dvec3() - centre).dot(n).abs() / extent)
            .fold(0.0, f64::max);
        if off <= PLANE_TOLERANCE {
            Ok((n, centre))
        } else {
            Err(off)
        }
    }

    pub(super) fn new(source: String, vertices: Vec<Vertex>, indices: Vec<u32>) -> Mesh {
        let mut min = DVec3::splat(f64::INFINITY);
        let mut max = DVec3::splat(f64::NEG_INFINITY);
        for v in &vertices {
            let p = Vec3::from_array(v.position).as_dvec3();
            min = min.min(p);
            max = max.max(p);
        }
        Mesh {
            source,
            vertices,
            indices,
            bounds: Aabb { min, max },
            lods: Vec::new(),
        }
    }

    /// Unit sphere at the origin, `segments` around Y and `rings` from pole to
    /// pole, smooth normals; u runs with the longitude, v from +Y (0) to -Y (1).
    pub fn sphere(segments: u32, rings: u32) -> Mesh {
        let mut vertices = Vec::with_capacity(((segments + 1) * (rings + 1)) as usize);
        for r in 0..=rings {
            let v = r as f32 / rings as f32;
            let theta = v * PI;
            for s in 0..=segments {
                let u = s as f32 / segments as f32;
                let phi = u * 2.0 * PI;
                let n = [theta.sin() * phi.sin(), theta.cos(), theta.sin() * phi.cos()];
                vertices.push(Vertex {
                    position: n,
                    normal: n,
                    uv: [u, v],
                });
            }
        }
        let mut indices = Vec::with_capacity((segments * rings * 6) as usize);
        let row = segments + 1;
        for r in 0..rings {
            for s in 0..segments {
                let a = r * row + s;
                let b = a + row;
                // a (top-left) b (below) a+1 (right): counter-clockwise from outside.
                if r != 0 {
                    indices.extend_from_slice(&[a, b, a + 1]);
                }
                if r != rings - 1 {
                    indices.extend_from_slice(&[a + 1, b, b + 1]);
                }
            }
        }
        Mesh::new("sphere".into(), vertices, indices)
    }

    /// The cube [-1, 1]^3 with a flat normal and full 0..1 UVs on each face.
    pub fn cube() -> Mesh {
        let mut vertices = Vec::with_capacity(24);
        let mut indices = Vec::with_capacity(36);
        for axis in 0..3 {
            for sign in [1.0f32, -1.0] {
                let mut n = [0.0f32; 3];
                n[axis] = sign;
                let n3 = Vec3::from_array(n);
                // Tangent frame (t, b) with t x b = n, so t, b order is CCW from outside.
                let helper = if axis == 1 { Vec3::Z } else { Vec3::Y };
                let t = helper.cross(n3).normalize();
                let b = n3.cross(t);
                let base = vertices.len() as u32;
                for (du, dv) in [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let p = n3 + t * du + b * dv;
                    vertices.push(Vertex {
                        position: p.to_array(),
                        normal: n,
                        uv: [(du + 1.0) * 0.5, (1.0 - dv) * 0.5],
                    });
                }
                indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
            }
        }
        Mesh::new("cube".into(), vertices, indices)
    }

    /// A 2x2 square in XZ at y = 0 facing +Y; u along +X, v along +Z.
    pub fn plane() -> Mesh {
        let n = [0.0, 1.0, 0.0];
        let vertices = vec![
            Vertex {
                position: [-1.0, 0.0, -1.0],
                normal: n,
                uv: [0.0, 0.0],
            },
            Vertex {
                position: [-1.0, 0.0, 1.0],
                normal: n,
                uv: [0.0, 1.0],
            },
            Vertex {
                position: [1.0, 0.0, 1.0],
                normal: n,
                uv: [1.0, 1.0],
            },
            Vertex {
                position: [1.0, 0.0, -1.0],
                normal: n,
                uv: [1.0, 0.0],
            },
        ];
        Mesh::new("plane".into(), vertices, vec![0, 1, 2, 0, 2, 3])
    }

    /// Loads every model of an OBJ file into one mesh (triangulated, one index
    /// per vertex). Missing normals are computed (area-weighted), missing UVs are zero.
    pub fn load_obj(path: &Path) -> Result<Mesh, String> {
        let (models, _materials) =
            tobj::load_obj(path, &tobj::GPU_LOAD_OPTIONS).map_err(|e| format!("cannot read OBJ: {e}"))?;
        let all: Vec<&tobj::Model> = models.iter().collect();
        Mesh::of_obj_models(path.display().to_string(), &all, "the OBJ file")
    }

    /// One mesh of OBJ `models` (their vertices and triangles appended),
    /// named `name`; `what` names them in messages ("the OBJ file",
    /// "material \"steel\"").
    pub fn of_obj_models(name: String, models: &[&tobj::Model], what: &str) -> Result<Mesh, String> {
        let mut vertices: Vec<Vertex> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        for model in models {
            let m = &model.mesh;
            let count = m.positions.len() / 3;
            let base = vertices.len() as u32;
            let has_normals = m.normals.len() == m.positions.len();
            let has_uvs = m.texcoords.len() == count * 2;
            for i in 0..count {
                let p = [m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]];
                if p.iter().any(|x| !x.is_finite()) {
                    return Err(format!(
                        "model \"{}\": vertex {} has a non-finite position",
                        model.name,
                        i + 1
                    ));
                }
                let normal = if has_normals {
                    [m.normals[3 * i], m.normals[3 * i + 1], m.normals[3 * i + 2]]
                } else {
                    [0.0; 3]
                };
                let uv = if has_uvs {
                    // OBJ's v runs up; images' rows run down.
                    [m.texcoords[2 * i], 1.0 - m.texcoords[2 * i + 1]]
                } else {
                    [0.0; 2]
                };
                vertices.push(Vertex {
                    position: p,
                    normal,
                    uv,
                });
            }
            for &i in &m.indices {
                if i as usize >= count {
                    return Err(format!("model \"{}\": index {} is out of range", model.name, i + 1));
                }
                indices.push(base + i);
            }
            if !has_normals {
                compute_normals(&mut vertices[base as usize..], &m.indices);
            }
        }
        if indices.is_empty() {
            return Err(format!("{what} holds no triangles"));
        }
        // A mesh of only degenerate triangles draws nothing and has no
        // surface to reflect or light.
        let area = |t: &[u32]| {
            let p = |i: u32| Vec3::from_array(vertices[i as usize].position);
            (p(t[1]) - p(t[0])).cross(p(t[2]) - p(t[0])).length()
        };
        if !indices.chunks_exact(3).any(|t| area(t) > 0.0) {
            return Err(format!(
                "all {} triangles of {what} are degenerate (no area)",
                indices.len() / 3
            ));
        }
        normalize_normals(&mut vertices);
        Ok(Mesh::new(name, vertices, indices))
    }
}

/// Every vertex normal of unit length; one that is zero or not finite (a
/// vertex of degenerate triangles only) points up.
pub(super) fn normalize_normals(vertices: &mut [Vertex]) {
    for v in vertices {
        let n = Vec3::from_array(v.normal);
        v.normal = if n.is_finite() && n.length() > 0.0 {
            n.normalize().to_array()
        } else {
            [0.0, 1.0, 0.0]
        };
    }
}

/// Area-weighted vertex normals from the triangles (cross products are area-weighted as they come).
pub(super) fn compute_normals(vertices: &mut [Vertex], indices: &[u32]) {
    let mut acc = vec![Vec3::ZERO; vertices.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0] as usize, t[1] as usize, t[2] as usize];
        let pa = Vec3::from_array(vertices[a].position);
        let pb = Vec3::from_array(vertices[b].position);
        let pc = Vec3::from_array(vertices[c].position);
        let n = (pb - pa).cross(pc - pa);
        acc[a] += n;
        acc[b] += n;
        acc[c] += n;
    }
    for (v, n) in vertices.iter_mut().zip(acc) {
        v.normal = n.to_array();
    }
}
