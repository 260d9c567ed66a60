//! Levels of detail, built when a mesh loads. Level 0 is the mesh itself;
//! each coarser level has about half the triangles of the one before and an
//! error bound: how far (in the mesh's own units) its surface may lie from
//! level 0's. The plan draws each object at the coarsest level whose bound,
//! projected from the view, stays under a texel (src/render/plan/lod.rs).
//!
//! The built-in sphere's levels are exact tessellations with fewer segments,
//! each with its vertices on the sphere and its normals exact: its bound is
//! measured against the true sphere. An OBJ's are made by meshoptimizer's
//! simplifier (the `meshopt` crate), which keeps its vertices and reports the
//! error it made.

use super::mesh::{LodLevel, Mesh, Vertex};
use glam::{DVec3, Vec3};

/// At most this many levels besides level 0.
pub const MAX_COARSER_LEVELS: usize = 6;
/// No level below this many triangles is made.
pub const MIN_TRIANGLES: usize = 32;
/// A level must keep at most this share of the triangles of the one before
/// (the simplifier can stop short where the topology holds it).
const MIN_REDUCTION: f64 = 0.75;
/// Nor one whose error passes this share of the mesh's bounding diagonal:
/// it would be chosen only for objects a few texels across.
const MAX_RELATIVE_ERROR: f64 = 0.1;

impl Mesh {
    /// The triangles of level `level` (0: the mesh; the plan names only
    /// levels the mesh has).
    pub fn level_triangles(&self, level: usize) -> usize {
        match level {
            0 => self.indices.len() / 3,
            l => self.lods[l - 1].indices.len() / 3,
        }
    }

    /// The error bound of every level, level 0's (0) first.
    pub fn level_errors(&self) -> impl Iterator<Item = f64> + '_ {
        std::iter::once(0.0).chain(self.lods.iter().map(|l| l.error))
    }

    /// Levels 1.. by meshoptimizer's simplifier, each from level 0 with half
    /// the triangles of the one before, until it stops reducing.
    pub fn simplified_levels(&self) -> Vec<LodLevel> {
        let bytes: &[u8] = bytemuck::cast_slice(&self.vertices);
        let Ok(adapter) = meshopt::VertexDataAdapter::new(bytes, size_of::<Vertex>(), 0) else {
            return Vec::new();
        };
        let diagonal = (self.bounds.max - self.bounds.min).length();
        let mut levels: Vec<LodLevel> = Vec::new();
        let mut previous = self.indices.len();
        let fine = triangles(&self.vertices, &self.indices);
        let fine_tree = TriangleTree::new(&fine);
        while levels.len() < MAX_COARSER_LEVELS {
            let target = previous / 2 / 3 * 3;
            if target < MIN_TRIANGLES * 3 {
                break;
            }
            let mut error = 0.0f32;
            let mut indices = meshopt::simplify(
                &self.indices,
                &adapter,
                target,
                f32::MAX,
                meshopt::SimplifyOptions::ErrorAbsolute,
                Some(&mut error),
            );
            let error = error as f64;
            if indices.len() as f64 > previous as f64 * MIN_REDUCTION
                || indices.len() < MIN_TRIANGLES * 3
                || !error.is_finite()
                || error > diagonal * MAX_RELATIVE_ERROR
            {
                break;
            }
            let vertices = meshopt::optimize_vertex_fetch(&mut indices, &self.vertices);
            previous = indices.len();
            // The simplifier's own figure runs up to 2.2 times short of the
            // distance measured on the knot: measure it.
            let coarse = triangles(&vertices, &indices);
            let error = error.max(hausdorff(&fine, &coarse, &fine_tree, &TriangleTree::new(&coarse)));
            if error > diagonal * MAX_RELATIVE_ERROR {
                break;
            }
            levels.push(LodLevel {
                vertices,
                indices,
                error,
            });
        }
        levels
    }
}

type Triangle = [DVec3; 3];

fn triangles(vertices: &[Vertex], indices: &[u32]) -> Vec<Triangle> {
    let p = |i: u32| Vec3::from_array(vertices[i as usize].position).as_dvec3();
    indices.chunks_exact(3).map(|t| [p(t[0]), p(t[1]), p(t[2])]).collect()
}

/// Points spread over each triangle: its corners, edge midpoints and centre.
fn samples(triangles: &[Triangle]) -> impl Iterator<Item = DVec3> + '_ {
    triangles
        .iter()
        .flat_map(|&[a, b, c]| [a, b, c, (a + b) / 2.0, (b + c) / 2.0, (c + a) / 2.0, (a + b + c) / 3.0])
}

/// The two-sided distance between two surfaces, measured at the sample
/// points of each (`samples`) against the other's triangles.
fn hausdorff(a: &[Triangle], b: &[Triangle], a_tree: &TriangleTree<'_>, b_tree: &TriangleTree<'_>) -> f64 {
    let one_way = |from: &[Triangle], to: &TriangleTree<'_>| samples(from).map(|q| to.distance(q)).fold(0.0, f64::max);
    one_way(a, b_tree).max(one_way(b, a_tree))
}

/// A bounding-volume tree over triangles for nearest-point queries.
struct TriangleTree<'a> {
    triangles: &'a [Triangle],
    /// Triangle indices, in the order the leaves hold them.
    order: Vec<u32>,
    /// (min, max, first, count): a leaf when `count` > 0, else its children
    /// are nodes `first` and `first + 1`.
    nodes: Vec<(DVec3, DVec3, u32, u32)>,
}

const LEAF_TRIANGLES: usize = 4;

impl<'a> TriangleTree<'a> {
    fn new(triangles: &'a [Triangle]) -> TriangleTree<'a> {
        let mut tree = TriangleTree {
            triangles,
            order: (0..triangles.len() as u32).collect(),
            nodes: vec![(DVec3::ZERO, DVec3::ZERO, 0, 0)],
        };
        tree.split(0, 0, triangles.len());
        tree
    }

    fn split(&mut self, node: usize, first: usize, count: usize) {
        let tris = &self.triangles;
        let (mut min, mut max) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for &t in &self.order[first..first + count] {
            for p in tris[t as usize] {
                min = min.min(p);
                max = max.max(p);
            }
        }
        if count <= LEAF_TRIANGLES {
            self.nodes[node] = (min, max, first as u32, count as u32);
            return;
        }
        // Halve at the median centre along the longest axis.
        let axis = (max - min).max_position();
        let centre = |t: &u32| tris[*t as usize].iter().map(|p| p[axis]).sum::<f64>();
        self.order[first..first + count].sort_by(|a, b| centre(a).total_cmp(&centre(b)));
        let children = self.nodes.len();
        self.nodes[node] = (min, max, children as u32, 0);
        self.nodes.push((DVec3::ZERO, DVec3::ZERO, 0, 0));
        self.nodes.push((DVec3::ZERO, DVec3::ZERO, 0, 0));
        let half = count / 2;
        self.split(children, first, half);
        self.split(children + 1, first + half, count - half);
    }

    /// The distance from `q` to the nearest triangle.
    fn distance(&self, q: DVec3) -> f64 {
        let box_distance = |n: usize| {
            let (min, max, _, _) = self.nodes[n];
            (min - q).max(q - max).max(DVec3::ZERO).length()
        };
        let mut best = f64::INFINITY;
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            if box_distance(n) >= best {
                continue;
            }
            let (_, _, first, count) = self.nodes[n];
            if count > 0 {
                for &t in &self.order[first as usize..(first + count) as usize] {
                    let [a, b, c] = self.triangles[t as usize];
                    best = best.min((closest_point(q, a, b, c) - q).length());
                }
            } else {
                let (l, r) = (first as usize, first as usize + 1);
                // The nearer child last: popped first.
                if box_distance(l) < box_distance(r) {
                    stack.extend([r, l]);
                } else {
                    stack.extend([l, r]);
                }
            }
        }
        best
    }
}

impl Mesh {
    /// The built-in sphere (`Mesh::sphere`) with its levels 1..: the same UV
    /// sphere with 1/sqrt(2) of the segments and rings each time (about half
    /// the triangles; the error of a chord grows as the square of its angle,
    /// so about twice the error), down to `min_segments` around.
    pub fn sphere_with_levels(segments: u32, rings: u32, min_segments: u32) -> Mesh {
        let mut sphere = Mesh::sphere(segments, rings);
        sphere.lods = sphere_levels(sphere_deviation(&sphere), (segments, rings), min_segments);
        sphere
    }
}

/// Levels 1.. of a UV sphere of `segments` x `rings` whose own deviation
/// from the true sphere is `finest` (see `Mesh::sphere_with_levels`).
fn sphere_levels(finest: f64, (segments, rings): (u32, u32), min_segments: u32) -> Vec<LodLevel> {
    let mut levels = Vec::new();
    for k in 1..=MAX_SPHERE_LEVELS {
        let step = |n: u32| ((n as f64 / 2f64.powf(k as f64 / 2.0) / 2.0).round() as u32 * 2).max(2);
        let (s, r) = (step(segments), step(rings));
        if s < min_segments {
            break;
        }
        let m = Mesh::sphere(s, r);
        // Both lie inside the true sphere, within their deviation of it
        // along every ray from its centre: within the larger of the two of
        // each other.
        let error = sphere_deviation(&m).max(finest);
        levels.push(LodLevel {
            vertices: m.vertices,
            indices: m.indices,
            error,
        });
    }
    levels
}

/// The sphere's levels halve their triangles in smaller steps than the
/// simplifier's: more of them.
pub const MAX_SPHERE_LEVELS: usize = 8;

/// How far a tessellation of the unit sphere with its vertices on it lies
/// from it: its triangles are chords, inside the sphere, so the farthest
/// point is the one of a triangle closest to the centre (the sphere's points
/// are no farther from the triangles, which cover every direction).
pub fn sphere_deviation(m: &Mesh) -> f64 {
    let p = |i: u32| Vec3::from_array(m.vertices[i as usize].position).as_dvec3();
    m.indices
        .chunks_exact(3)
        .map(|t| 1.0 - closest_to_origin(p(t[0]), p(t[1]), p(t[2])).length())
        .fold(0.0, f64::max)
}

/// The point of triangle abc closest to the origin (Ericson, "Real-Time
/// Collision Detection", 5.1.5).
pub fn closest_to_origin(a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    closest_point(DVec3::ZERO, a, b, c)
}

/// The point of triangle abc closest to `p`.
pub fn closest_point(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The farthest any of `points` lies from the triangles (brute force).
    fn farthest_from(points: &[DVec3], triangles: &[[DVec3; 3]]) -> f64 {
        points
            .iter()
            .map(|&q| {
                triangles
                    .iter()
                    .map(|[a, b, c]| (closest_point(q, *a, *b, *c) - q).length())
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    }

    fn samples(triangles: &[Triangle]) -> Vec<DVec3> {
        super::samples(triangles).collect()
    }

    #[test]
    fn the_tree_finds_the_nearest_triangle_as_brute_force_does() {
        let knot = Mesh::sphere(24, 12);
        let tris = triangles(&knot.vertices, &knot.indices);
        let tree = TriangleTree::new(&tris);
        for k in 0..200 {
            let f = k as f64;
            let q = DVec3::new((f * 0.37).sin() * 1.7, (f * 0.11).cos() * 1.3, (f * 0.23).sin() * 0.9);
            let want = farthest_from(&[q], &tris);
            assert!(
                (tree.distance(q) - want).abs() < 1e-12,
                "{q}: {} against {want}",
                tree.distance(q)
            );
        }
    }

    #[test]
    fn the_closest_point_of_a_triangle_is_on_it_and_nearest() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        // Inside, over an edge, past a corner.
        for (p, want) in [
            (DVec3::new(0.2, 0.2, 1.0), DVec3::new(0.2, 0.2, 0.0)),
            (DVec3::new(0.5, -1.0, 0.0), DVec3::new(0.5, 0.0, 0.0)),
            (DVec3::new(2.0, -1.0, 0.0), b),
            (DVec3::new(-1.0, 3.0, 0.0), c),
            (DVec3::new(1.0, 1.0, 0.0), DVec3::new(0.5, 0.5, 0.0)),
            // Past corner a, and over edge ac.
            (DVec3::new(-1.0, -1.0, 0.5), a),
            (DVec3::new(-1.0, 0.5, 0.0), DVec3::new(0.0, 0.5, 0.0)),
        ] {
            let q = closest_point(p, a, b, c);
            assert!((q - want).length() < 1e-12, "{p}: {q}, not {want}");
        }
    }

    #[test]
    fn the_sphere_levels_halve_and_their_bounds_hold_against_the_true_sphere() {
        let m0 = Mesh::sphere_with_levels(128, 64, 8);
        let levels = &m0.lods;
        let counts: Vec<usize> = levels.iter().map(|l| l.indices.len() / 3).collect();
        // 90x46, 64x32, 46x22, 32x16, 22x12, 16x8, 12x6 and 8x4 segments x rings.
        assert_eq!(counts, vec![8100, 3968, 1932, 960, 484, 224, 120, 48]);
        let finest = sphere_deviation(&m0);
        let mut last = finest;
        for (k, l) in levels.iter().enumerate() {
            assert!(l.error > last, "level {}: error {} after {last}", k + 1, l.error);
            last = l.error;
            // Every sampled point of the level lies within its bound of the
            // sphere, and every point of level 0 within it of the level.
            let tris = triangles(&l.vertices, &l.indices);
            let off_sphere = samples(&tris)
                .iter()
                .map(|q| (1.0 - q.length()).abs())
                .fold(0.0, f64::max);
            // Within the f32 rounding of the vertices.
            const ROUNDING: f64 = 1e-7;
            assert!(
                off_sphere <= l.error + ROUNDING,
                "level {}: {off_sphere} > {}",
                k + 1,
                l.error
            );

            let fine: Vec<DVec3> = m0
                .vertices
                .iter()
                .step_by(7)
                .map(|v| Vec3::from_array(v.position).as_dvec3())
                .collect();
            let off_level = farthest_from(&fine, &tris);
            assert!(
                off_level <= l.error + ROUNDING,
                "level {}: {off_level} > {}",
                k + 1,
                l.error
            );
            // Not loose: the bound is what the tessellation makes, 1 - cos
            // of half a segment's angle or more.
            let segments = [90, 64, 46, 32, 22, 16, 12, 8][k];
            let chord = 1.0 - (std::f64::consts::PI / segments as f64).cos();
            assert!(l.error < 2.5 * chord, "level {}: {} against {chord}", k + 1, l.error);
        }
    }

    #[test]
    fn the_simplifiers_levels_halve_and_stay_within_their_measured_bounds() {
        let knot =
            Mesh::load_obj(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/knot.obj")).unwrap();
        let levels = knot.simplified_levels();
        assert!(levels.len() >= 2, "{} levels", levels.len());
        let full = triangles(&knot.vertices, &knot.indices);
        let fine: Vec<DVec3> = knot
            .vertices
            .iter()
            .map(|v| Vec3::from_array(v.position).as_dvec3())
            .collect();
        let mut previous = knot.indices.len();
        for (k, l) in levels.iter().enumerate() {
            assert!(
                l.indices.len() as f64 <= previous as f64 * MIN_REDUCTION,
                "level {}",
                k + 1
            );
            previous = l.indices.len();
            assert!(l.indices.iter().all(|&i| (i as usize) < l.vertices.len()), "compacted");
            let tris = triangles(&l.vertices, &l.indices);
            // Both ways: level 0's vertices from the level, the level's
            // points from level 0.
            let finer: Vec<DVec3> = tris
                .iter()
                .flat_map(|&[a, b, c]| {
                    (0..=4).flat_map(move |i| {
                        (0..=4 - i).map(move |j| a + (b - a) * (i as f64 / 4.0) + (c - a) * (j as f64 / 4.0))
                    })
                })
                .collect();
            let measured = farthest_from(&fine, &tris).max(farthest_from(&finer, &full));
            // Measured by brute force at finer samples: the stored bound
            // holds within 2% (the samples are not every point).
            assert!(
                measured <= l.error * 1.02,
                "level {}: measured {measured}, stored {}",
                k + 1,
                l.error
            );
        }
    }
}
