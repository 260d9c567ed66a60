//! Whether a mirror's mesh can show itself in its own reflection (issue 21:
//! the probe lookups leave the reflector out of its own probe, so a concave
//! mirror misses what it shows of itself).
//!
//! A reflected ray leaves a mirror point on the front side of the surface
//! there. It meets the mirror again only if some part of the mirror lies in
//! front of that point's tangent plane. So a mesh cannot see itself when
//! - it is flat: every triangle lies in one plane, and a ray leaving it on
//!   the front side never comes back to it; or
//! - it is closed (every edge is shared by two triangles, one each way) and
//!   convex: no vertex lies in front of any triangle's plane. The triangles
//!   then bound a convex body and only its outside is ever seen.
//!
//! Anything else may see itself: an open mesh (a bowl is seen from inside),
//! a concave one (a torus, two mirror wings in a corner). The test is
//! conservative within its tolerances: it may say "may see itself" of a
//! mesh that never does (a rounding it cannot tell from a dent), and says
//! "cannot" of a mesh only as far as a sag or a dent of 1e-5 of its size
//! (PLANE_TOLERANCE, CONVEX_TOLERANCE), which only grazing rays could meet.
//! It judges the
//! positions; what interpolated normals do near a silhouette is left as the
//! shading leaves it for every mirror.

use super::mesh::Mesh;
use glam::{DVec3, Vec3};
use std::collections::HashMap;

/// What the test found.
#[derive(Debug, Clone, PartialEq)]
pub enum SelfSight {
    /// Every vertex in one plane.
    Flat,
    /// Closed, and no vertex in front of any triangle's plane.
    ClosedConvex,
    /// It may see itself; why, for messages.
    MaySee(String),
}

impl SelfSight {
    pub fn may_see_itself(&self) -> bool {
        matches!(self, SelfSight::MaySee(_))
    }
}

/// How far a vertex may lie in front of a triangle's plane (relative to
/// the mesh's bounding diagonal) and still count as behind it: the float
/// rounding of positions written as f32, with room to spare. (That rounding
/// grows with the coordinates, not the diagonal: a small mesh far from its
/// own origin may be called "may see itself", the safe way to be wrong.)
pub const CONVEX_TOLERANCE: f64 = 1e-5;

/// Vertices this close (relative to the diagonal) are one point: seams
/// duplicate positions for their texture coordinates or normals.
const WELD_TOLERANCE: f64 = 1e-6;

/// Vertices per cluster of the convexity test's bounding spheres.
const CLUSTER: usize = 32;

/// What `Mesh::self_sight` says of the built-in mesh `name` (None: not a
/// built-in): the sphere and the cube are closed and convex, the plane flat.
pub(super) fn built_in(name: &str) -> Option<SelfSight> {
    match name {
        "sphere" | "cube" => Some(SelfSight::ClosedConvex),
        "plane" => Some(SelfSight::Flat),
        _ => None,
    }
}

impl Mesh {
    /// Whether this mesh (level 0) can see itself: see the module.
    pub fn self_sight(&self) -> SelfSight {
        if self.flat_plane().is_ok() {
            return SelfSight::Flat;
        }
        let diagonal = (self.bounds.max - self.bounds.min).length();
        if !(diagonal > 0.0 && diagonal.is_finite()) {
            return SelfSight::MaySee("it has no extent".into());
        }
        let (points, ids) = weld(self, diagonal * WELD_TOLERANCE);
        let triangles: Vec<[u32; 3]> = self
            .indices
            .chunks_exact(3)
            .map(|t| [ids[t[0] as usize], ids[t[1] as usize], ids[t[2] as usize]])
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        if let Err(why) = closed(&triangles) {
            return SelfSight::MaySee(why);
        }
        match in_front(&points, &triangles, diagonal * CONVEX_TOLERANCE) {
            Some((_, t, by)) => SelfSight::MaySee(format!(
                "it is concave: a vertex lies {by:.3e} in front of triangle {t}'s plane"
            )),
            None => SelfSight::ClosedConvex,
        }
    }
}

/// Distinct positions (within `tolerance`) and each vertex's index among them.
fn weld(mesh: &Mesh, tolerance: f64) -> (Vec<DVec3>, Vec<u32>) {
    let cell = |p: DVec3| (p / (tolerance * 4.0)).floor().as_i64vec3();
    let mut grid: HashMap<glam::I64Vec3, Vec<u32>> = HashMap::new();
    let mut points: Vec<DVec3> = Vec::new();
    let mut ids = Vec::with_capacity(mesh.vertices.len());
    for v in &mesh.vertices {
        let p = Vec3::from_array(v.position).as_dvec3();
        let c = cell(p);
        // A point within the tolerance lies in this cell or a neighbour.
        let mut found = None;
        'search: for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let near = c + glam::I64Vec3::new(dx, dy, dz);
                    for &i in grid.get(&near).into_iter().flatten() {
                        if points[i as usize].distance(p) <= tolerance {
                            found = Some(i);
                            break 'search;
                        }
                    }
                }
            }
        }
        let id = found.unwrap_or_else(|| {
            points.push(p);
            let i = (points.len() - 1) as u32;
            grid.entry(c).or_default().push(i);
            i
        });
        ids.push(id);
    }
    (points, ids)
}

/// Ok when every edge of `triangles` is used once in each direction.
fn closed(triangles: &[[u32; 3]]) -> Result<(), String> {
    if triangles.is_empty() {
        return Err("it has no triangle with area".into());
    }
    // Per undirected edge (low, high): uses from low to high, and back.
    let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let e = edges.entry((a.min(b), a.max(b))).or_default();
            if a < b {
                e.0 += 1;
            } else {
                e.1 += 1;
            }
        }
    }
    let open = edges.values().filter(|&&(f, b)| (f, b) != (1, 1)).count();
    if open == 0 {
        Ok(())
    } else {
        Err(format!(
            "it is not closed: {open} of its {} edges are not shared by two triangles facing the same way",
            edges.len()
        ))
    }
}

/// The first vertex found more than `tolerance` in front of a triangle's
/// plane: (vertex, triangle, how far). Vertices are grouped in clusters
/// (in the order the mesh lists them, which keeps neighbours together)
/// with bounding spheres, and a cluster wholly behind a plane is skipped.
fn in_front(points: &[DVec3], triangles: &[[u32; 3]], tolerance: f64) -> Option<(usize, usize, f64)> {
    let clusters: Vec<(DVec3, f64, std::ops::Range<usize>)> = (0..points.len())
        .step_by(CLUSTER)
        .map(|start| {
            let range = start..(start + CLUSTER).min(points.len());
            let members = &points[range.clone()];
            let centre = members.iter().sum::<DVec3>() / members.len() as f64;
            let radius = members.iter().map(|p| p.distance(centre)).fold(0.0, f64::max);
            (centre, radius, range)
        })
        .collect();
    for (t, tri) in triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|i| points[i as usize]);
        let n = (b - a).cross(c - a);
        let len = n.length();
        if len.is_nan() || len <= 0.0 {
            continue;
        }
        let n = n / len;
        let d = n.dot(a) + tolerance;
        for (centre, radius, range) in &clusters {
            if n.dot(*centre) + radius <= d {
                continue;
            }
            for v in range.clone() {
                let by = n.dot(points[v]) - d;
                if by > 0.0 {
                    return Some((v, t, by + tolerance));
                }
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::mesh::Vertex;

    fn mesh(points: &[DVec3], triangles: &[[u32; 3]]) -> Mesh {
        let vertices = points
            .iter()
            .map(|p| Vertex {
                position: p.as_vec3().to_array(),
                ..Default::default()
            })
            .collect();
        Mesh::new("test".into(), vertices, triangles.iter().flatten().copied().collect())
    }

    /// A small xorshift, so the random hulls are the same on every run.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The convex hull of points in general position, by brute force: a
    /// triangle of three points is a face when every other point lies
    /// behind it, wound counter-clockwise from outside.
    fn hull(points: &[DVec3]) -> Vec<[u32; 3]> {
        let mut faces = Vec::new();
        let n = points.len();
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    let normal = (points[j] - points[i]).cross(points[k] - points[i]);
                    let side = |p: DVec3| normal.dot(p - points[i]);
                    let others = (0..n).filter(|&m| m != i && m != j && m != k);
                    let (front, back) = others.fold((0, 0), |(f, b), m| {
                        let s = side(points[m]);
                        (f + usize::from(s > 0.0), b + usize::from(s < 0.0))
                    });
                    if front == 0 {
                        faces.push([i as u32, j as u32, k as u32]);
                    } else if back == 0 {
                        faces.push([i as u32, k as u32, j as u32]);
                    }
                }
            }
        }
        faces
    }

    #[test]
    fn the_shipped_convex_and_flat_meshes_cannot_see_themselves() {
        // The built-in sphere at the tessellation a mirror is drawn at (its
        // level 0, 128 x 64) and coarser ones (its seam and poles repeat
        // positions: welded), the cube (split normals: welded), the plane
        // (flat).
        for (segments, rings) in [(128, 64), (64, 32), (32, 16), (8, 4)] {
            assert_eq!(
                Mesh::sphere(segments, rings).self_sight(),
                SelfSight::ClosedConvex,
                "{segments}x{rings}"
            );
        }
        assert_eq!(Mesh::cube().self_sight(), SelfSight::ClosedConvex);
        assert_eq!(Mesh::plane().self_sight(), SelfSight::Flat);
    }

    #[test]
    fn random_convex_hulls_cannot_see_themselves_and_a_dent_makes_them_see() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        for round in 0..40 {
            // Points in a squashed, shifted ball: their hull is a convex
            // polyhedron of triangles; some points are inside it (unused).
            let count = 8 + round % 16;
            let scale = DVec3::new(1.0 + 3.0 * rng.next(), 0.2 + rng.next(), 1.0 + rng.next());
            let shift = DVec3::new(rng.next(), rng.next(), rng.next()) * 10.0;
            let points: Vec<DVec3> = (0..count)
                .map(|_| {
                    let p = DVec3::new(rng.next(), rng.next(), rng.next()) * 2.0 - 1.0;
                    p * scale + shift
                })
                .collect();
            let faces = hull(&points);
            let m = mesh(&points, &faces);
            assert_eq!(
                m.self_sight(),
                SelfSight::ClosedConvex,
                "hull {round} of {count} points"
            );
            // Push one hull vertex in past the centre: the hull's faces
            // around it now fold inwards.
            let used = faces[0][0] as usize;
            let centre = points.iter().sum::<DVec3>() / count as f64;
            let mut dented = points.clone();
            dented[used] = centre + (centre - points[used]) * 0.2;
            let sight = mesh(&dented, &faces).self_sight();
            assert!(
                matches!(&sight, SelfSight::MaySee(why) if why.contains("concave")),
                "dented hull {round}: {sight:?}"
            );
        }
        // Past the first cluster of the test's bounding spheres: one vertex
        // of a 561-vertex sphere (on its equator, away from the seam) pulled
        // in by a tenth of the radius.
        let mut sphere = Mesh::sphere(32, 16);
        assert!(sphere.vertices.len() > 8 * CLUSTER);
        let v = &mut sphere.vertices[8 * 33 + 16];
        assert!(v.position[1].abs() < 1e-6, "an equator vertex");
        v.position = v.position.map(|c| c * 0.9);
        let sight = sphere.self_sight();
        assert!(
            matches!(&sight, SelfSight::MaySee(why) if why.contains("concave")),
            "{sight:?}"
        );
    }

    #[test]
    fn the_shipped_concave_meshes_may_see_themselves() {
        // scenes/assets/make_assets.py's torus and two-wing corner (two
        // closed boxes: each wing lies in front of the other's inner face),
        // and the torus knot.
        let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets");
        for name in ["torus.obj", "corner.obj", "knot.obj"] {
            let mesh = Mesh::load_obj(&assets.join(name)).unwrap();
            let sight = mesh.self_sight();
            assert!(
                matches!(&sight, SelfSight::MaySee(why) if why.contains("concave")),
                "{name}: {sight:?}"
            );
        }
    }

    #[test]
    fn open_and_concave_meshes_may_see_themselves() {
        // The sphere without its lower half: a bowl, seen from inside.
        let sphere = Mesh::sphere(16, 8);
        let upper: Vec<u32> = sphere
            .indices
            .chunks_exact(3)
            .filter(|t| t.iter().all(|&i| sphere.vertices[i as usize].position[1] >= -1e-6))
            .flatten()
            .copied()
            .collect();
        let bowl = Mesh::new("bowl".into(), sphere.vertices.clone(), upper);
        let sight = bowl.self_sight();
        assert!(
            matches!(&sight, SelfSight::MaySee(why) if why.contains("not closed")),
            "{sight:?}"
        );
        // The sphere with its triangles wound inside out: closed, but every
        // triangle faces inwards, so every other vertex lies in front.
        let inverted: Vec<u32> = sphere
            .indices
            .chunks_exact(3)
            .flat_map(|t| [t[0], t[2], t[1]])
            .collect();
        let inside_out = Mesh::new("inside out".into(), sphere.vertices.clone(), inverted);
        let sight = inside_out.self_sight();
        assert!(
            matches!(&sight, SelfSight::MaySee(why) if why.contains("concave")),
            "{sight:?}"
        );
    }
}
