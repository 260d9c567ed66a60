//! The rasterizer's per-frame GPU data and the pure CPU step that fills it from
//! a scene and its frame plan: the views (the main camera, then six faces per
//! probe render) and the draws, each relative to its view's origin, computed in
//! f64 and only then rounded to f32.

use super::layout::{planar_view, ProbeLayout};
use crate::gpu_scene::bindings::*;
use crate::gpu_scene::camera::{view_to_clip, DepthRange};
use crate::gpu_scene::view::{FrameUniforms, GpuView, MAIN_VIEW};
use crate::render::plan::mirror::PlanarCamera;
use crate::render::plan::{Draw, FramePlan, ProbeRender, Reflection};
use crate::scene::{Lookup, Scene, SelfSight};
use bytemuck::{Pod, Zeroable};
use glam::{DMat3, DMat4, DVec3, IVec4, Mat4, Vec4};

/// One object as one view origin draws it (glsl/include/raster.glsl's `Draw`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct GpuDraw {
    pub object_to_world: Mat4,
    pub normal_to_world: Mat4,
    /// x: the object's index (its material), y: probe slot (planar: its
    /// layer), REFLECT_ENVIRONMENT or REFLECT_TRACE, z: LOOKUP_* of the probe
    /// (LOOKUP_PLANAR for a planar one), w: the probe's mip level (planar:
    /// its camera's view).
    pub params: IVec4,
    /// Mirrors: xyz the probe centre relative to the view origin; w the
    /// reflections a traced ray may still make.
    pub probe: Vec4,
    /// Mirrors: the proxy box of the box lookup (hybrid: the scene's bounds,
    /// where its march stops), relative to the view origin; box_min.w:
    /// hybrid, the probe's cube in the distance pyramids; box_max.w:
    /// planar, the view that samples it exactly.
    pub box_min: Vec4,
    pub box_max: Vec4,
    /// `object_to_world`'s inverse: from the view origin to object space,
    /// where a self-tracing mirror's tree lies (zero for every other draw,
    /// which never reads it).
    pub world_to_object: Mat4,
    /// x: the first node of the mirror's own tree in the self BVH (-1: it
    /// traces nothing of itself; src/render/self_bvh.rs); y: the
    /// reflections its hits on itself may spend (`Draw::self_trace`); z: 1
    /// where the mirror may see itself and traces nothing of itself (a ray
    /// traced from it would show what its picture leaves out; march.glsl's
    /// probe_too_coarse does not trace for it); w: 0.
    pub self_bvh: IVec4,
}
const _: () = assert!(size_of::<GpuDraw>() == 272);

/// One recorded draw: which `GpuDraw` it reads, which mesh it draws, and (in
/// a probe render) the cube faces it is drawn into.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DrawCall {
    pub draw_index: u32,
    pub mesh: usize,
    pub faces: u8,
    /// The mesh's level of detail (`Draw::lod`).
    pub lod: u8,
}

/// Everything the rasterizer's shaders read for one frame. View 0 is the main
/// camera; views 1..=P each planar probe's camera (in planar order, read by
/// the mirrors that sample it); then six views (+X..-Z) for each probe
/// render, in `FramePlan::renders` order (a planar render uses its first). Draws are per origin: the main camera's, then
/// one group per probe render, shared by its six faces.
#[derive(Debug, Clone)]
pub struct FrameData {
    pub frame: FrameUniforms,
    pub views: Vec<GpuView>,
    pub draws: Vec<GpuDraw>,
    pub main_calls: Vec<DrawCall>,
    /// Per probe render, its draw calls.
    pub render_calls: Vec<Vec<DrawCall>>,
}

/// A planar probe's camera as a view: relative to its mirrored eye, with the
/// sky unprojecting through the projection without the oblique near plane.
fn planar_gpu_view(scene: &Scene, camera: &PlanarCamera) -> GpuView {
    GpuView {
        clip_to_world: camera.without_oblique.inverse().as_mat4(),
        ..GpuView::new(scene, camera.eye, camera.world_to_clip)
    }
}

/// The 90 degree, square, unflipped projection every cube face uses.
pub fn face_projection(depth: DepthRange) -> DMat4 {
    view_to_clip(std::f64::consts::FRAC_PI_2, 1.0, depth)
}

impl FrameData {
    /// `self_roots`: per object, its tree in the self BVH (`self_bvh::build`;
    /// empty or -1: none).
    pub fn build(scene: &Scene, plan: &FramePlan, self_roots: &[i32]) -> FrameData {
        let mut data = FrameData {
            frame: FrameUniforms::new(scene),
            views: vec![GpuView::main(scene)],
            draws: Vec::new(),
            main_calls: Vec::new(),
            render_calls: Vec::new(),
        };
        let planar: Vec<_> = plan.probes.iter().filter_map(|p| p.planar).collect();
        data.views
            .extend(planar.iter().map(|p| planar_gpu_view(scene, &p.camera)));
        let origin = (scene.camera.eye, plan.main_read_slot);
        data.main_calls = data.push_draws(scene, plan, origin, &plan.main_draws, self_roots);
        for (round, render) in plan.renders() {
            let probe = &plan.probes[render.probe];
            match &probe.planar {
                // Its render draws with its own view (`planar_view`); the six
                // slots keep every render's faces at 6 * render.
                Some(p) => {
                    let own = data.views[planar_view(p.index) as usize];
                    data.views.extend([own; 6]);
                }
                None => {
                    let proj = face_projection(probe.depth);
                    for face in ProbeRender::FACES {
                        data.views
                            .push(GpuView::new(scene, probe.centre, proj * face.world_to_view()));
                    }
                }
            }
            let origin = (probe.centre, round.read_slot);
            let calls = data.push_draws(scene, plan, origin, &render.draws, self_roots);
            data.render_calls.push(calls);
        }
        data
    }

    /// The draws of one view origin, whose mirrors sample the probes in `read_slot`.
    fn push_draws(
        &mut self,
        scene: &Scene,
        plan: &FramePlan,
        (origin, read_slot): (DVec3, Option<usize>),
        draws: &[Draw],
        self_roots: &[i32],
    ) -> Vec<DrawCall> {
        let lookup = match scene.render.lookup {
            Lookup::Infinite | Lookup::Trace => LOOKUP_INFINITE,
            Lookup::Box => LOOKUP_BOX,
            Lookup::Distance => LOOKUP_DISTANCE,
            Lookup::Hybrid => LOOKUP_HYBRID,
        };
        let scene_bounds = scene.bounds();
        let mut calls = Vec::with_capacity(draws.len());
        for d in draws {
            let o = &scene.objects[d.object];
            let relative = DMat4::from_translation(-origin) * o.object_to_world;
            // Only its direction matters (the shader normalizes): scaled so
            // that its largest entry is 1, a tiny object's inverse does not
            // overflow f32.
            let normal = DMat3::from_mat4(o.object_to_world).inverse().transpose();
            let largest = normal.to_cols_array().iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let normal = if largest.is_finite() && largest > 0.0 {
                normal * (1.0 / largest)
            } else {
                normal
            };
            // Hybrid: the probe's cube among every slot's, and the reflections
            // a ray it cannot answer may still make when traced.
            let (mut cube, left_after_probe) = (0, scene.render.bounces.saturating_sub(1));
            // Planar: the view that sees the mirror exactly as its probe's
            // camera was mirrored from (main, or the planar probe it serves).
            let mut viewer = 0;
            let (reflection, probe, proxy, left, level) = match d.reflection {
                Reflection::Probe(p) => {
                    let probe = &plan.probes[p];
                    // Hybrid's march stops where its ray leaves the scene's
                    // bounds (march.glsl's scene_exit): no proxy of its own.
                    let proxy = match scene.objects[probe.reflector].probe_box {
                        Some(b) if lookup != LOOKUP_HYBRID => b,
                        _ => scene_bounds,
                    };
                    cube = ProbeLayout::new(plan.probes.len(), plan.slot_count()).index(read_slot.unwrap_or(0), p);
                    match probe.planar {
                        // Its layer in the slot, and its camera's view in .w.
                        Some(planar) => {
                            let viewing = planar.viewer.and_then(|q| plan.probes[q].planar);
                            viewer = viewing.map_or(MAIN_VIEW, |q| planar_view(q.index));
                            (
                                planar.index as i32,
                                probe.centre,
                                proxy,
                                left_after_probe,
                                planar_view(planar.index) as i32,
                            )
                        }
                        None => (p as i32, probe.centre, proxy, left_after_probe, probe.level as i32),
                    }
                }
                Reflection::Trace(left) => (REFLECT_TRACE, DVec3::ZERO, scene_bounds, left, 0),
                Reflection::Environment | Reflection::None => (REFLECT_ENVIRONMENT, DVec3::ZERO, scene_bounds, 0, 0),
            };
            let lookup = match d.reflection {
                Reflection::Probe(p) if plan.probes[p].planar.is_some() => LOOKUP_PLANAR,
                _ => lookup,
            };
            // The plan says which mirrors trace themselves, and how far.
            let (self_root, self_left) = match (d.self_trace, self_roots.get(d.object)) {
                (Some(left), Some(&root)) if root >= 0 => (root, left as i32),
                _ => (-1, 0),
            };
            calls.push(DrawCall {
                draw_index: self.draws.len() as u32,
                mesh: o.mesh,
                faces: d.faces,
                lod: d.lod,
            });
            self.draws.push(GpuDraw {
                object_to_world: relative.as_mat4(),
                normal_to_world: DMat4::from_mat3(normal).as_mat4(),
                params: IVec4::new(d.object as i32, reflection, lookup as i32, level),
                probe: (probe - origin).as_vec3().extend(left as f32),
                box_min: (proxy.min - origin).as_vec3().extend(cube as f32),
                box_max: (proxy.max - origin).as_vec3().extend(viewer as f32),
                // Only a mirror that walks its own tree reads it.
                world_to_object: if self_root >= 0 {
                    relative.inverse().as_mat4()
                } else {
                    Mat4::ZERO
                },
                // A mirror that may see itself but does not trace itself
                // (`--no-self`, `self = "off"`): what a ray traced from it
                // meets of it, its picture leaves out.
                self_bvh: IVec4::new(
                    self_root,
                    self_left,
                    i32::from(self_root < 0 && matches!(o.self_sight, Some(SelfSight::MaySee(_)))),
                    0,
                ),
            });
        }
        calls
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::frame::layout::first_face_view;
    use crate::scene::RenderOverrides;
    use std::path::Path;

    #[test]
    fn far_from_the_origin_matrices_stay_exact_relative_to_the_eye() {
        // 1e7 units from the origin an f32 world position is off by ~0.5; relative
        // to the eye it must be as exact as near the origin.
        let text = r#"
            [camera]
            eye = [10000000.0, 0.0, 10000005.0]
            target = [10000000.0, 0.0, 10000000.0]
            [[object]]
            mesh = "cube"
            translate = [10000000.25, 0.0, 10000000.0]
            scale = 0.125
            material = { kind = "unlit" }
        "#;
        let scene = Scene::parse(Path::new("far.toml"), text, &RenderOverrides::default()).unwrap();
        let data = FrameData::build(&scene, &FramePlan::new(&scene), &[]);
        let m = data.draws[0].object_to_world;
        let corner = m.transform_point3(glam::Vec3::ONE);
        assert_eq!(corner, glam::Vec3::new(0.375, 0.125, -4.875));
    }

    #[test]
    fn view_zero_is_the_camera_then_probe_faces() {
        let text = r#"
            [camera]
            eye = [0.0, 0.0, 5.0]
            target = [0.0, 0.0, 0.0]
            [[light]]
            kind = "point"
            position = [1.0, 2.0, 3.0]
            [[object]]
            mesh = "sphere"
            translate = [0.0, 1.0, 0.0]
            material = { kind = "mirror", tint = [0.5, 0.5, 0.5] }
            [[object]]
            mesh = "plane"
            material = { kind = "lambert" }
        "#;
        let scene = Scene::parse(Path::new("p.toml"), text, &RenderOverrides::default()).unwrap();
        let plan = FramePlan::new(&scene);
        let data = FrameData::build(&scene, &plan, &[]);
        assert_eq!(data.views.len(), 7);
        assert_eq!(data.main_calls.len(), 2);
        assert_eq!(data.render_calls.len(), 1);
        assert_eq!(data.render_calls[0].len(), 1, "the mirror is not in its own probe");
        assert_eq!(first_face_view(0, 0), 1);
        // The point light relative to each view origin.
        assert_eq!(data.views[0].lights[0].position, Vec4::new(1.0, 2.0, -2.0, 1.0));
        assert_eq!(data.views[1].lights[0].position, Vec4::new(1.0, 1.0, 3.0, 1.0));
        // The mirror in the main pass samples probe 0 and names its own material.
        let mirror = data.draws[data.main_calls[0].draw_index as usize];
        assert_eq!(mirror.params.x, 0, "object 0's material");
        assert_eq!(mirror.params.y, 0, "probe 0");
        let plane = data.draws[data.render_calls[0][0].draw_index as usize];
        assert_eq!(plane.params.x, 1);
        assert_eq!(plane.params.y, REFLECT_ENVIRONMENT);
    }

    #[test]
    fn a_hybrid_mirror_carries_the_scene_bounds_and_a_box_mirror_its_proxy() {
        // The box lookup reads the mirror's [object.probe] box; hybrid's march
        // stops where its ray leaves every object's bounds (march.glsl's
        // scene_exit), whatever box the file gives. Relative to the eye.
        let text = |lookup: &str| {
            format!(
                "[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n[render]\nlookup = \"{lookup}\"\n\
                 [[object]]\nmesh = \"sphere\"\nmaterial = {{ kind = \"mirror\" }}\n\
                 [object.probe]\nbox_min = [-1.0, -2.0, -3.0]\nbox_max = [1.0, 2.0, 3.0]\n\
                 [[object]]\nmesh = \"cube\"\ntranslate = [3.0, 0.0, 0.0]\nmaterial = {{ kind = \"lambert\" }}\n"
            )
        };
        for (lookup, lo, hi) in [
            (
                "box",
                glam::Vec3::new(-1.0, -2.0, -8.0),
                glam::Vec3::new(1.0, 2.0, -2.0),
            ),
            (
                "hybrid",
                glam::Vec3::new(-1.0, -1.0, -6.0),
                glam::Vec3::new(4.0, 1.0, -4.0),
            ),
        ] {
            let scene = Scene::parse(Path::new("b.toml"), &text(lookup), &RenderOverrides::default()).unwrap();
            let plan = FramePlan::new(&scene);
            let data = FrameData::build(&scene, &plan, &[]);
            let mirror = data.draws[data.main_calls[0].draw_index as usize];
            assert_eq!(mirror.params.x, 0, "{lookup}: the mirror's draw");
            assert_eq!(
                (mirror.box_min.truncate(), mirror.box_max.truncate()),
                (lo, hi),
                "{lookup}"
            );
        }
    }

    #[test]
    fn a_flattened_objects_normal_matrix_stays_finite_in_f32() {
        // Scale 1e-39 along y: the inverse transpose holds 1e39, above f32's
        // largest 3.4e38; scaled to a largest entry of 1 it keeps the direction.
        let text = "[camera]\neye = [0.0, 2.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n\
                    [[object]]\nmesh = \"sphere\"\nscale = [1.0, 1e-39, 2.0]\nmaterial = { kind = \"lambert\" }\n";
        let scene = Scene::parse(Path::new("flat.toml"), text, &RenderOverrides::default()).unwrap();
        let data = FrameData::build(&scene, &FramePlan::new(&scene), &[]);
        let n = data.draws[0].normal_to_world;
        assert!(n.to_cols_array().iter().all(|x| x.is_finite()), "{n}");
        let up = n.transform_vector3(glam::Vec3::new(0.3, 0.5, 0.2)).normalize();
        assert!((up - glam::Vec3::Y).length() < 1e-6, "a flat disc faces +y: {up}");
    }
}
