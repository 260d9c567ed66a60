//! A bounding volume hierarchy over every triangle of the scene (for the
//! reference and lookup "trace"), built on the
//! CPU in camera-relative f32 (positions are computed in f64 relative to the
//! eye, like the rasterizer's), flattened for the GPU's traversal.

use super::bindings::BVH_STACK;
use crate::error::{Error, Result};
use crate::scene::{Mesh, Scene};
use crate::vk::{Buffer, Device};
use ash::vk;
use bytemuck::{Pod, Zeroable};
use glam::{DMat3, DMat4, DVec3, Vec3, Vec4};
use std::sync::Arc;

/// One triangle with its shading attributes, as glsl/include/bvh.glsl reads it.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct GpuTriangle {
    /// xyz: the three corners relative to the eye; p0.w holds the object index.
    pub p: [Vec4; 3],
    /// xyz: vertex normals in world space.
    pub n: [Vec4; 3],
    /// uv0.xy, uv1.xy.
    pub uv01: Vec4,
    /// uv2.xy.
    pub uv2: Vec4,
}
const _: () = assert!(size_of::<GpuTriangle>() == 128);

/// A node: bounds, and in min.w / max.w (as bits) either the first child
/// (count 0; the second child follows it) or the first triangle and its count.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct GpuNode {
    pub min: Vec4,
    pub max: Vec4,
}
const _: () = assert!(size_of::<GpuNode>() == 32);

pub struct Bvh {
    pub nodes: Vec<GpuNode>,
    pub triangles: Vec<GpuTriangle>,
    /// Levels below the root (0: the root is a leaf). Median splits keep it
    /// at ceil(log2(triangles / LEAF_SIZE)).
    pub depth: u32,
}

const LEAF_SIZE: usize = 4;

impl Bvh {
    /// Every object's triangles, relative to `origin`.
    pub fn build(scene: &Scene, origin: DVec3) -> Bvh {
        let mut tris = Vec::new();
        for (object, o) in scene.objects.iter().enumerate() {
            let m = DMat4::from_translation(-origin) * o.object_to_world;
            let normal = DMat3::from_mat4(o.object_to_world).inverse().transpose();
            push_triangles(&mut tris, &scene.meshes[o.mesh], (m, normal), object as u32);
        }
        Bvh::over(tris)
    }

    /// One mesh's triangles in its own object space (p0.w holds 0).
    pub fn of_mesh(mesh: &Mesh) -> Bvh {
        let mut tris = Vec::new();
        push_triangles(&mut tris, mesh, (DMat4::IDENTITY, DMat3::IDENTITY), 0);
        Bvh::over(tris)
    }

    fn over(tris: Vec<GpuTriangle>) -> Bvh {
        let mut order: Vec<usize> = (0..tris.len()).collect();
        let centroids: Vec<Vec3> = tris
            .iter()
            .map(|t| (t.p[0].truncate() + t.p[1].truncate() + t.p[2].truncate()) / 3.0)
            .collect();
        let mut nodes = vec![GpuNode::zeroed()];
        let mut depth = 0;
        if !tris.is_empty() {
            depth = build_node(&tris, &centroids, &mut order, 0, &mut nodes, 0);
        } else {
            // An empty tree: a leaf with no triangles whose bounds nothing hits.
            nodes[0] = GpuNode {
                min: Vec3::splat(f32::MAX).extend(f32::from_bits(0)),
                max: Vec3::splat(-f32::MAX).extend(f32::from_bits(0)),
            };
        }
        let triangles = order.iter().map(|&i| tris[i]).collect();
        Bvh {
            nodes,
            triangles,
            depth,
        }
    }

    /// Appends `other` after this tree's nodes and triangles (its indices
    /// shifted to match) and returns its root's node index.
    pub fn append(&mut self, other: &Bvh) -> u32 {
        let (node_base, tri_base) = (self.nodes.len() as u32, self.triangles.len() as u32);
        self.nodes.extend(other.nodes.iter().map(|n| {
            let (first, count) = (n.min.w.to_bits(), n.max.w.to_bits());
            let base = if count == 0 { node_base } else { tri_base };
            GpuNode {
                min: n.min.truncate().extend(f32::from_bits(first + base)),
                max: n.max,
            }
        }));
        self.triangles.extend_from_slice(&other.triangles);
        self.depth = self.depth.max(other.depth);
        node_base
    }
}

/// `mesh`'s triangles, positions through `m` and normals through `normal`,
/// each naming `object`.
fn push_triangles(tris: &mut Vec<GpuTriangle>, mesh: &Mesh, (m, normal): (DMat4, DMat3), object: u32) {
    let pos: Vec<Vec3> = mesh
        .vertices
        .iter()
        .map(|v| m.transform_point3(Vec3::from_array(v.position).as_dvec3()).as_vec3())
        .collect();
    let nrm: Vec<Vec3> = mesh
        .vertices
        .iter()
        .map(|v| {
            (normal * Vec3::from_array(v.normal).as_dvec3())
                .normalize_or_zero()
                .as_vec3()
        })
        .collect();
    for t in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [t[0] as usize, t[1] as usize, t[2] as usize];
        let uv = |i: usize| mesh.vertices[i].uv;
        tris.push(GpuTriangle {
            p: [
                pos[a].extend(f32::from_bits(object)),
                pos[b].extend(0.0),
                pos[c].extend(0.0),
            ],
            n: [nrm[a].extend(0.0), nrm[b].extend(0.0), nrm[c].extend(0.0)],
            uv01: Vec4::new(uv(a)[0], uv(a)[1], uv(b)[0], uv(b)[1]),
            uv2: Vec4::new(uv(c)[0], uv(c)[1], 0.0, 0.0),
        });
    }
}

impl Bvh {
    /// The triangles' corners in BVH order, for a hardware acceleration
    /// structure that must report the same triangle indices.
    pub fn corners(&self) -> Vec<[[f32; 3]; 3]> {
        self.triangles
            .iter()
            .map(|t| t.p.map(|p| p.truncate().to_array()))
            .collect()
    }
}

/// A BVH's nodes and triangles in host-visible storage buffers, rewritten in
/// place when the scene moves (the shape depends on the triangle count alone).
pub struct BvhBuffers {
    pub nodes: Buffer,
    pub triangles: Buffer,
}

impl Bvh {
    /// Refuses a tree deeper than the shaders' traversal stack holds
    /// (`BVH_STACK` entries: a depth-first walk keeps at most depth + 1),
    /// instead of letting the walk drop children.
    pub fn check_depth(&self) -> Result<()> {
        if self.depth + 1 >= BVH_STACK {
            return Err(Error::BadInput(format!(
                "the scene's BVH of {} triangles is {} levels deep; ray traversal holds {} (BVH_STACK)",
                self.triangles.len(),
                self.depth,
                BVH_STACK - 1
            )));
        }
        Ok(())
    }
}

impl BvhBuffers {
    pub fn new(device: &Arc<Device>, name: &str, bvh: &Bvh) -> Result<BvhBuffers> {
        bvh.check_depth()?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        Ok(BvhBuffers {
            nodes: Buffer::with_data(
                device,
                &format!("{name} nodes"),
                bytemuck::cast_slice(&bvh.nodes),
                storage,
            )?,
            triangles: Buffer::with_data(
                device,
                &format!("{name} triangles"),
                bytemuck::cast_slice(&bvh.triangles),
                storage,
            )?,
        })
    }

    /// Writes a rebuilt BVH of the same scene. The GPU must not be reading
    /// these buffers (the caller's frame-in-flight slot is free).
    pub fn rewrite(&mut self, bvh: &Bvh) -> Result<()> {
        bvh.check_depth()?;
        let nodes: &[u8] = bytemuck::cast_slice(&bvh.nodes);
        let tris: &[u8] = bytemuck::cast_slice(&bvh.triangles);
        if nodes.len() as u64 > self.nodes.size || tris.len() as u64 > self.triangles.size {
            return Err(Error::BadInput(
                "the scene's triangles changed since its BVH buffers were made".into(),
            ));
        }
        self.nodes.write(0, nodes);
        self.triangles.write(0, tris);
        Ok(())
    }
}

fn bounds(tris: &[GpuTriangle], ids: &[usize]) -> (Vec3, Vec3) {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for &i in ids {
        for p in &tris[i].p {
            lo = lo.min(p.truncate());
            hi = hi.max(p.truncate());
        }
    }
    (lo, hi)
}

/// Fills node `at` with the triangles `ids` (a window of `order` starting at
/// `first`): a leaf when few, else split at the median centroid of the longest
/// axis. Returns the levels below it.
fn build_node(
    tris: &[GpuTriangle],
    centroids: &[Vec3],
    order: &mut [usize],
    first: usize,
    nodes: &mut Vec<GpuNode>,
    at: usize,
) -> u32 {
    let (lo, hi) = bounds(tris, order);
    if order.len() <= LEAF_SIZE {
        nodes[at] = GpuNode {
            min: lo.extend(f32::from_bits(first as u32)),
            max: hi.extend(f32::from_bits(order.len() as u32)),
        };
        return 0;
    }
    let (clo, chi) = order.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(a, b), &i| (a.min(centroids[i]), b.max(centroids[i])),
    );
    let extent = chi - clo;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| centroids[a][axis].total_cmp(&centroids[b][axis]));
    let left = nodes.len();
    nodes.push(GpuNode::zeroed());
    nodes.push(GpuNode::zeroed());
    nodes[at] = GpuNode {
        min: lo.extend(f32::from_bits(left as u32)),
        max: hi.extend(f32::from_bits(0)),
    };
    let (a, b) = order.split_at_mut(mid);
    let below = build_node(tris, centroids, a, first, nodes, left);
    1 + below.max(build_node(tris, centroids, b, first + mid, nodes, left + 1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::RenderOverrides;
    use std::path::Path;

    #[test]
    fn every_triangle_sits_in_one_leaf_inside_its_ancestors() {
        let text = "[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
            [[object]]\nmesh = \"sphere\"\nmaterial = { kind = \"mirror\" }\n\
            [[object]]\nmesh = \"cube\"\ntranslate = [3.0, 0.0, 0.0]\nmaterial = { kind = \"unlit\" }\n";
        let scene = Scene::parse(Path::new("b.toml"), text, &RenderOverrides::default()).unwrap();
        let bvh = Bvh::build(&scene, scene.camera.eye);
        let total = scene.meshes.iter().map(|m| m.indices.len() / 3).sum::<usize>();
        assert_eq!(bvh.triangles.len(), total);
        let mut seen = vec![0u32; total];
        fn walk(bvh: &Bvh, n: usize, lo: Vec3, hi: Vec3, seen: &mut [u32]) {
            let node = bvh.nodes[n];
            assert!(node.min.truncate().cmpge(lo - 1e-6).all() && node.max.truncate().cmple(hi + 1e-6).all());
            let (a, count) = (node.min.w.to_bits() as usize, node.max.w.to_bits() as usize);
            if count == 0 {
                walk(bvh, a, node.min.truncate(), node.max.truncate(), seen);
                walk(bvh, a + 1, node.min.truncate(), node.max.truncate(), seen);
            } else {
                for t in &bvh.triangles[a..a + count] {
                    for p in &t.p {
                        assert!(p.truncate().cmpge(node.min.truncate() - 1e-6).all());
                        assert!(p.truncate().cmple(node.max.truncate() + 1e-6).all());
                    }
                }
                for s in &mut seen[a..a + count] {
                    *s += 1;
                }
            }
        }
        walk(
            &bvh,
            0,
            Vec3::splat(f32::NEG_INFINITY),
            Vec3::splat(f32::INFINITY),
            &mut seen,
        );
        assert!(seen.iter().all(|&s| s == 1), "each triangle in exactly one leaf");
        // Relative to the eye: the sphere's nearest point is 4 units in front.
        let z_max = bvh
            .triangles
            .iter()
            .flat_map(|t| t.p.iter().map(|p| p.z))
            .fold(f32::MIN, f32::max);
        assert!((z_max + 4.0).abs() < 1e-5, "{z_max}");
    }

    #[test]
    fn appended_trees_keep_their_own_triangles_under_their_own_roots() {
        // The self BVH: each mesh's object-space tree after the one before,
        // its children and leaves shifted, found from the root append gives.
        let text = "[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
            [[object]]\nmesh = \"sphere\"\ntranslate = [9.0, 0.0, 0.0]\nmaterial = { kind = \"mirror\" }\n\
            [[object]]\nmesh = \"cube\"\nmaterial = { kind = \"unlit\" }\n";
        let scene = Scene::parse(Path::new("b.toml"), text, &RenderOverrides::default()).unwrap();
        let (sphere, cube) = (Bvh::of_mesh(&scene.meshes[0]), Bvh::of_mesh(&scene.meshes[1]));
        let mut all = Bvh::of_mesh(&scene.meshes[0]);
        let root = all.append(&cube);
        assert_eq!(root as usize, sphere.nodes.len());
        assert_eq!(all.depth, sphere.depth.max(cube.depth));
        // Every triangle reachable from a root, each once, and exactly that
        // tree's, in object space (the sphere's translation is not in it).
        fn leaves(bvh: &Bvh, n: usize, out: &mut Vec<usize>) {
            let node = bvh.nodes[n];
            let (a, count) = (node.min.w.to_bits() as usize, node.max.w.to_bits() as usize);
            if count == 0 {
                leaves(bvh, a, out);
                leaves(bvh, a + 1, out);
            } else {
                out.extend(a..a + count);
            }
        }
        for (tree, first_node, first_tri) in [(&sphere, 0, 0), (&cube, root as usize, sphere.triangles.len())] {
            let mut found = Vec::new();
            leaves(&all, first_node, &mut found);
            found.sort_unstable();
            let expected: Vec<usize> = (first_tri..first_tri + tree.triangles.len()).collect();
            assert_eq!(found, expected);
            for (i, t) in tree.triangles.iter().enumerate() {
                assert_eq!(all.triangles[first_tri + i].p[0], t.p[0]);
            }
        }
        let x_max = sphere
            .triangles
            .iter()
            .flat_map(|t| t.p.iter().map(|p| p.x))
            .fold(f32::MIN, f32::max);
        assert!(
            (x_max - 1.0).abs() < 1e-6,
            "the unit sphere about its own origin: {x_max}"
        );
    }

    #[test]
    fn median_splits_keep_the_tree_shallow_and_a_deep_one_is_refused() {
        let text = "[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
            [[object]]\nmesh = \"sphere\"\nmaterial = { kind = \"mirror\" }\n";
        let scene = Scene::parse(Path::new("b.toml"), text, &RenderOverrides::default()).unwrap();
        let mut bvh = Bvh::build(&scene, scene.camera.eye);
        let n = bvh.triangles.len();
        // Halving until a leaf holds at most LEAF_SIZE.
        let expected = (n as f64 / LEAF_SIZE as f64).log2().ceil() as u32;
        assert_eq!(bvh.depth, expected, "{n} triangles");
        bvh.check_depth().unwrap();
        bvh.depth = BVH_STACK - 1;
        let e = bvh.check_depth().unwrap_err().to_string();
        assert!(
            e.contains(&format!(
                "is {} levels deep; ray traversal holds {}",
                BVH_STACK - 1,
                BVH_STACK - 1
            )),
            "{e}"
        );
    }
}
