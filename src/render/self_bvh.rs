//! Self-reflection (issue 21): a probe never holds its own reflector, so a
//! concave mirror's rays first meet its own triangles, traced against an
//! object-space BVH of that one mesh (glsl/include/self_trace.glsl), and go
//! to the probe only where they miss it (which mirrors: the plan's
//! `self_trace`). The trees of every mesh that needs one are built once,
//! when the renderer is made, in one pair of buffers (set 1's
//! BINDING_SELF_NODES and BINDING_SELF_TRIANGLES); a scene without such a
//! mirror builds and binds none, and its shaders are the ones without.

use super::plan::self_trace::traces_itself;
use crate::error::Result;
use crate::gpu_scene::bvh::{Bvh, BvhBuffers};
use crate::scene::Scene;
use crate::vk::Device;
use std::collections::HashMap;
use std::sync::Arc;

/// The object-space trees of every mesh some mirror traces itself in,
/// one after the other, and per object the node its tree starts at (-1:
/// it traces nothing of itself). None where no object does.
pub fn build(scene: &Scene) -> Option<(Bvh, Vec<i32>)> {
    let mut all: Option<Bvh> = None;
    let mut by_mesh = HashMap::new();
    let mut roots = vec![-1; scene.objects.len()];
    for (i, o) in scene.objects.iter().enumerate() {
        if !traces_itself(scene, o) {
            continue;
        }
        let root = *by_mesh.entry(o.mesh).or_insert_with(|| {
            let tree = Bvh::of_mesh(&scene.meshes[o.mesh]);
            match &mut all {
                Some(a) => a.append(&tree),
                None => {
                    all = Some(tree);
                    0
                }
            }
        });
        roots[i] = root as i32;
    }
    all.map(|a| (a, roots))
}

/// The trees on the GPU and the roots the draws name.
pub struct SelfBvh {
    pub buffers: BvhBuffers,
    /// Per object, its tree's first node (-1: none).
    pub roots: Vec<i32>,
}

impl SelfBvh {
    pub fn new(device: &Arc<Device>, scene: &Scene) -> Result<Option<SelfBvh>> {
        let Some((bvh, roots)) = build(scene) else {
            return Ok(None);
        };
        Ok(Some(SelfBvh {
            buffers: BvhBuffers::new(device, "self BVH", &bvh)?,
            roots,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::RenderOverrides;
    use std::path::Path;

    fn scene(text: &str, overrides: &RenderOverrides) -> Scene {
        let camera = "[camera]\neye = [0.0, 0.0, 9.0]\ntarget = [0.0, 0.0, 0.0]\n";
        Scene::parse(Path::new("scenes/s.toml"), &format!("{camera}{text}"), overrides).unwrap()
    }

    #[test]
    fn only_mirrors_that_trace_themselves_get_a_tree_and_one_mesh_gets_one() {
        let text = r#"
            [[object]]
            mesh = "assets/torus.obj"
            material = { kind = "mirror" }
            [[object]]
            mesh = "sphere"
            translate = [3.0, 0.0, 0.0]
            material = { kind = "mirror" }
            [[object]]
            mesh = "assets/torus.obj"
            translate = [-3.0, 0.0, 0.0]
            material = { kind = "mirror" }
            [[object]]
            mesh = "assets/corner.obj"
            translate = [0.0, 3.0, 0.0]
            material = { kind = "mirror" }
            [[object]]
            mesh = "assets/corner.obj"
            translate = [0.0, -3.0, 0.0]
            material = { kind = "mirror" }
            [object.probe]
            self = "off"
            [[object]]
            mesh = "assets/knot.obj"
            translate = [0.0, 0.0, -3.0]
            material = { kind = "mirror", roughness = 0.3 }
            [[object]]
            mesh = "assets/corner.obj"
            translate = [0.0, 0.0, 3.0]
            material = { kind = "lambert" }
        "#;
        let o = RenderOverrides {
            lookup: Some("distance".into()),
            ..Default::default()
        };
        let s = scene(text, &o);
        let (bvh, roots) = build(&s).unwrap();
        // The two tori share the first tree, the corner's follows it; the
        // sphere (convex), the corner told "off", the rough knot and the
        // lambert corner trace nothing of themselves.
        assert_eq!(roots[0], 0);
        assert_eq!(roots[2], 0);
        let torus_nodes = Bvh::of_mesh(&s.meshes[s.objects[0].mesh]).nodes.len();
        assert_eq!(roots[3] as usize, torus_nodes);
        assert_eq!([roots[1], roots[4], roots[5], roots[6]], [-1; 4]);
        let triangles = |i: usize| s.meshes[s.objects[i].mesh].indices.len() / 3;
        assert_eq!(bvh.triangles.len(), triangles(0) + triangles(3));
        // Lookup "trace" traces the whole scene, and no bounce no reflection.
        for o in [
            RenderOverrides {
                lookup: Some("trace".into()),
                ..Default::default()
            },
            RenderOverrides {
                bounces: Some(0),
                ..o.clone()
            },
            RenderOverrides {
                no_self: true,
                ..o.clone()
            },
        ] {
            assert!(build(&scene(text, &o)).is_none(), "{o:?}");
        }
    }

    #[test]
    fn of_the_shipped_scenes_only_the_concave_mirrors_build_a_tree() {
        let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let mut built = Vec::new();
        for entry in std::fs::read_dir(&scenes).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "toml") {
                continue;
            }
            let o = RenderOverrides {
                lookup: Some("hybrid".into()),
                ..Default::default()
            };
            let scene = Scene::load(&path, &o).unwrap_or_else(|e| panic!("{e}"));
            if build(&scene).is_some() {
                built.push(path.file_stem().unwrap().to_string_lossy().into_owned());
            }
        }
        built.sort();
        assert_eq!(built, ["corner", "torus"]);
    }
}
