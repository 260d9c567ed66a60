//! Host mirrors of the GLSL blocks in glsl/include/bindings.glsl, and the pure
//! CPU step that fills them from a scene and its frame plan: every matrix is
//! computed in f64 relative to its pass origin and only then rounded to f32.

use super::bindings::*;
use super::camera::{camera_world_to_view, view_to_clip, DepthRange};
use super::plan::{Draw, FramePlan, ProbeRender, Reflection};
use crate::scene::{Environment, Light, Lookup, MaterialKind, Scene};
use bytemuck::{Pod, Zeroable};
use glam::{DMat3, DMat4, DVec3, IVec4, Mat4, Vec4};

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct GpuLight {
    pub position: Vec4,
    pub color: Vec4,
}
const _: () = assert!(size_of::<GpuLight>() == 32);

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct GpuFrame {
    pub env_kind: IVec4,
    pub env_color: Vec4,
    pub sh: [Vec4; 9],
    /// x: how far a traced ray starts off a surface; y: the scene's diagonal.
    pub scene: Vec4,
}
const _: () = assert!(size_of::<GpuFrame>() == 192);

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct GpuPass {
    pub world_to_clip: Mat4,
    pub clip_to_world: Mat4,
    pub counts: IVec4,
    pub lights: [GpuLight; MAX_LIGHTS as usize],
}
const _: () = assert!(size_of::<GpuPass>() == 144 + 32 * MAX_LIGHTS as usize);

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct GpuDraw {
    pub object_to_world: Mat4,
    pub normal_to_world: Mat4,
    pub color: Vec4,
    /// x: material, y: texture slot or -1, z: probe slot, REFLECT_ENVIRONMENT or
    /// REFLECT_TRACE, w: LOOKUP_* of the probe.
    pub params: IVec4,
    /// Mirrors: xyz the probe centre relative to the pass origin; w the
    /// reflections a traced ray may still make.
    pub probe: Vec4,
    /// Mirrors: the proxy box of the box lookup, relative to the pass origin.
    pub box_min: Vec4,
    pub box_max: Vec4,
}
const _: () = assert!(size_of::<GpuDraw>() == 208);

/// One recorded draw: which `GpuDraw` it reads and which mesh it draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DrawCall {
    pub draw_index: u32,
    pub mesh: usize,
}

/// Everything the GPU reads for one frame. Pass 0 is the main camera; then six
/// passes (+X..-Z) for each probe render, in `FramePlan::renders` order. Draws
/// are per origin: the main camera's, then one group per probe render, shared
/// by its six faces (a single-pass strategy draws each once for all six).
#[derive(Debug, Clone)]
pub struct FrameData {
    pub frame: GpuFrame,
    pub passes: Vec<GpuPass>,
    pub draws: Vec<GpuDraw>,
    pub main_calls: Vec<DrawCall>,
    /// Per probe render, its draw calls.
    pub render_calls: Vec<Vec<DrawCall>>,
}

pub const MAIN_PASS: u32 = 0;

/// The pass index of face +X of probe render `render` (the others follow).
pub fn first_face_pass(render: usize) -> u32 {
    1 + 6 * render as u32
}

impl FrameData {
    pub fn build(scene: &Scene, plan: &FramePlan) -> FrameData {
        let mut data = FrameData {
            frame: gpu_frame(scene),
            passes: Vec::new(),
            draws: Vec::new(),
            main_calls: Vec::new(),
            render_calls: Vec::new(),
        };
        let cam = &scene.camera;
        let aspect = scene.render.width as f64 / scene.render.height as f64;
        let view_to_clip_main = view_to_clip(cam.fov_y.to_radians(), aspect, plan.main_depth);
        data.push_pass(scene, cam.eye, view_to_clip_main * camera_world_to_view(cam));
        data.main_calls = data.push_draws(scene, plan, cam.eye, &plan.main_draws);
        for (_, render) in plan.renders() {
            let probe = &plan.probes[render.probe];
            let proj = face_projection(probe.depth);
            for face in ProbeRender::FACES {
                data.push_pass(scene, probe.centre, proj * face.world_to_view());
            }
            let calls = data.push_draws(scene, plan, probe.centre, &render.draws);
            data.render_calls.push(calls);
        }
        data
    }

    fn push_pass(&mut self, scene: &Scene, origin: DVec3, world_to_clip: DMat4) {
        let mut lights = [GpuLight::zeroed(); MAX_LIGHTS as usize];
        for (slot, light) in lights.iter_mut().zip(&scene.lights) {
            *slot = match *light {
                Light::Directional { direction, radiance } => GpuLight {
                    position: direction.as_vec3().extend(0.0),
                    color: radiance.as_vec3().extend(0.0),
                },
                Light::Point { position, intensity } => GpuLight {
                    position: (position - origin).as_vec3().extend(1.0),
                    color: intensity.as_vec3().extend(0.0),
                },
            };
        }
        self.passes.push(GpuPass {
            world_to_clip: world_to_clip.as_mat4(),
            clip_to_world: world_to_clip.inverse().as_mat4(),
            counts: IVec4::new(scene.lights.len().min(MAX_LIGHTS as usize) as i32, 0, 0, 0),
            lights,
        });
    }

    fn push_draws(&mut self, scene: &Scene, plan: &FramePlan, origin: DVec3, draws: &[Draw]) -> Vec<DrawCall> {
        let lookup = match scene.render.lookup {
            Lookup::Infinite | Lookup::Trace => LOOKUP_INFINITE,
            Lookup::Box => LOOKUP_BOX,
            Lookup::Distance => LOOKUP_DISTANCE,
        };
        let scene_bounds = scene.bounds();
        let mut calls = Vec::with_capacity(draws.len());
        for d in draws {
            let o = &scene.objects[d.object];
            let relative = DMat4::from_translation(-origin) * o.object_to_world;
            let normal = DMat3::from_mat4(o.object_to_world).inverse().transpose();
            let (kind, color) = match o.material.kind {
                MaterialKind::Unlit => (MATERIAL_UNLIT, o.material.color),
                MaterialKind::Lambert => (MATERIAL_LAMBERT, o.material.color),
                MaterialKind::Mirror => (MATERIAL_MIRROR, o.material.tint),
            };
            let (reflection, probe, proxy, left) = match d.reflection {
                Reflection::Probe(p) => {
                    let probe = &plan.probes[p];
                    let proxy = scene.objects[probe.reflector].probe_box.unwrap_or(scene_bounds);
                    (p as i32, probe.centre, proxy, 0)
                }
                Reflection::Trace(left) => (REFLECT_TRACE, DVec3::ZERO, scene_bounds, left),
                Reflection::Environment | Reflection::None => (REFLECT_ENVIRONMENT, DVec3::ZERO, scene_bounds, 0),
            };
            calls.push(DrawCall {
                draw_index: self.draws.len() as u32,
                mesh: o.mesh,
            });
            self.draws.push(GpuDraw {
                object_to_world: relative.as_mat4(),
                normal_to_world: DMat4::from_mat3(normal).as_mat4(),
                color: color.as_vec3().extend(1.0),
                params: IVec4::new(
                    kind as i32,
                    o.material.texture.map_or(-1, |t| t as i32),
                    reflection,
                    lookup as i32,
                ),
                probe: (probe - origin).as_vec3().extend(left as f32),
                box_min: (proxy.min - origin).as_vec3().extend(0.0),
                box_max: (proxy.max - origin).as_vec3().extend(0.0),
            });
        }
        calls
    }
}

/// The 90 degree, square, unflipped projection every cube face uses.
pub fn face_projection(depth: DepthRange) -> DMat4 {
    view_to_clip(std::f64::consts::FRAC_PI_2, 1.0, depth)
}

fn gpu_frame(scene: &Scene) -> GpuFrame {
    let env = &scene.environment;
    let sh = scene.ambient;
    let diagonal = (scene.bounds().max - scene.bounds().min).length().max(1e-6);
    let (kind, color) = match env {
        Environment::Color(c) => (ENV_COLOR, *c),
        Environment::Equirect(_) => (ENV_EQUIRECT, DVec3::ZERO),
        Environment::Faces(_) => (ENV_FACES, DVec3::ZERO),
    };
    GpuFrame {
        env_kind: IVec4::new(kind as i32, 0, 0, 0),
        env_color: color.as_vec3().extend(1.0),
        sh: sh.0.map(|c| c.as_vec3().extend(0.0)),
        scene: Vec4::new((diagonal * 1e-5) as f32, diagonal as f32, 0.0, 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
        let data = FrameData::build(&scene, &FramePlan::new(&scene));
        let m = data.draws[0].object_to_world;
        let corner = m.transform_point3(glam::Vec3::ONE);
        assert_eq!(corner, glam::Vec3::new(0.375, 0.125, -4.875));
    }

    #[test]
    fn pass_zero_is_the_camera_then_probe_faces() {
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
        let data = FrameData::build(&scene, &plan);
        assert_eq!(data.passes.len(), 7);
        assert_eq!(data.main_calls.len(), 2);
        assert_eq!(data.render_calls.len(), 1);
        assert_eq!(data.render_calls[0].len(), 1, "the mirror is not in its own probe");
        assert_eq!(first_face_pass(0), 1);
        // The point light relative to each pass origin.
        assert_eq!(data.passes[0].lights[0].position, Vec4::new(1.0, 2.0, -2.0, 1.0));
        assert_eq!(data.passes[1].lights[0].position, Vec4::new(1.0, 1.0, 3.0, 1.0));
        // The mirror in the main pass samples probe 0 with its tint.
        let mirror = data.draws[data.main_calls[0].draw_index as usize];
        assert_eq!(mirror.params.x, MATERIAL_MIRROR as i32);
        assert_eq!(mirror.params.z, 0);
        assert_eq!(mirror.color, Vec4::new(0.5, 0.5, 0.5, 1.0));
    }
}
