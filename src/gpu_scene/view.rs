//! Host mirrors of the scene blocks in glsl/include/bindings.glsl and the pure
//! CPU steps that fill them: the frame's environment block, the main camera's
//! view, per-object materials. Positions are computed in f64 relative to the
//! view's origin and only then rounded to f32.

use super::bindings::*;
use super::camera::{camera_world_to_view, view_to_clip, DepthRange};
use crate::scene::{Environment, Light, MaterialKind, Scene};
use bytemuck::{Pod, Zeroable};
use glam::{DMat4, DVec3, IVec4, Mat4, Vec4};

#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    pub position: Vec4,
    pub color: Vec4,
}
const _: () = assert!(size_of::<GpuLight>() == 32);

/// The `Frame` uniform block: what every shader knows of the environment and
/// the scene's size (which follows the objects as they move).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct FrameUniforms {
    pub env_kind: IVec4,
    pub env_color: Vec4,
    pub sh: [Vec4; 9],
    /// x: 1e-5 of the scene's diagonal (the floor of a traced ray's offset,
    /// 1e-3 of it); y: the scene's diagonal;
    /// z: 1 with lookup "hybrid" (probe faces mark mirrors by a negative distance);
    /// w: `texel_pixels` (glsl/include/march.glsl's probe_too_coarse).
    pub scene: Vec4,
}
const _: () = assert!(size_of::<FrameUniforms>() == 192);

/// One camera: its projection and the lights relative to its origin.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuView {
    pub world_to_clip: Mat4,
    pub clip_to_world: Mat4,
    /// x: number of lights.
    pub counts: IVec4,
    pub lights: [GpuLight; MAX_LIGHTS as usize],
}
const _: () = assert!(size_of::<GpuView>() == 144 + 32 * MAX_LIGHTS as usize);

/// One scene object's material, at the object's index.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    /// Unlit colour, lambert albedo or mirror tint (w = 1).
    pub color: Vec4,
    /// x: MATERIAL_*, y: texture slot or -1; mirrors: z: 1 with Fresnel,
    /// w: the roughness's f32 bits.
    pub params: IVec4,
}
const _: () = assert!(size_of::<GpuMaterial>() == 32);

/// Views index 0 is the main camera in every renderer.
pub const MAIN_VIEW: u32 = 0;

impl FrameUniforms {
    pub fn new(scene: &Scene) -> FrameUniforms {
        let bounds = scene.bounds();
        let diagonal = (bounds.max - bounds.min).length().max(1e-6);
        let (kind, color) = match &scene.environment {
            Environment::Color(c) => (ENV_COLOR, *c),
            Environment::Equirect(_) => (ENV_EQUIRECT, DVec3::ZERO),
            Environment::Faces(_) => (ENV_FACES, DVec3::ZERO),
        };
        FrameUniforms {
            env_kind: IVec4::new(kind as i32, 0, 0, 0),
            env_color: color.as_vec3().extend(1.0),
            sh: scene.ambient.0.map(|c| c.as_vec3().extend(0.0)),
            scene: Vec4::new(
                (diagonal * 1e-5) as f32,
                diagonal as f32,
                if scene.render.lookup == crate::scene::Lookup::Hybrid {
                    1.0
                } else {
                    0.0
                },
                scene.render.texel_pixels as f32,
            ),
        }
    }
}

impl GpuView {
    /// A camera at `origin` (world) with `world_to_clip` for a world already
    /// shifted so that `origin` is at zero.
    pub fn new(scene: &Scene, origin: DVec3, world_to_clip: DMat4) -> GpuView {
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
        GpuView {
            world_to_clip: world_to_clip.as_mat4(),
            clip_to_world: world_to_clip.inverse().as_mat4(),
            counts: IVec4::new(scene.lights.len().min(MAX_LIGHTS as usize) as i32, 0, 0, 0),
            lights,
        }
    }

    /// The scene camera, relative to its eye, with near and far from the scene's bounds.
    pub fn main(scene: &Scene) -> GpuView {
        GpuView::new(scene, scene.camera.eye, GpuView::main_world_to_clip(scene))
    }

    /// The scene camera's world-to-clip, for positions relative to its eye.
    pub fn main_world_to_clip(scene: &Scene) -> DMat4 {
        let cam = &scene.camera;
        let aspect = scene.render.width as f64 / scene.render.height as f64;
        view_to_clip(cam.fov_y.to_radians(), aspect, main_depth(scene)) * camera_world_to_view(cam)
    }
}

/// Near and far planes of the scene camera.
pub fn main_depth(scene: &Scene) -> DepthRange {
    let cam = &scene.camera;
    DepthRange::for_camera(cam.eye, (cam.target - cam.eye).normalize(), &scene.bounds())
}

/// Every object's material, in object order: index i is `scene.objects[i]`,
/// the index a BVH triangle carries.
pub fn materials(scene: &Scene) -> Vec<GpuMaterial> {
    scene
        .objects
        .iter()
        .map(|o| {
            let (kind, color) = match o.material.kind {
                MaterialKind::Unlit => (MATERIAL_UNLIT, o.material.color),
                MaterialKind::Lambert => (MATERIAL_LAMBERT, o.material.color),
                MaterialKind::Mirror => (MATERIAL_MIRROR, o.material.tint),
            };
            let m = &o.material;
            GpuMaterial {
                color: color.as_vec3().extend(1.0),
                params: IVec4::new(
                    kind as i32,
                    m.texture.map_or(-1, |t| t as i32),
                    m.fresnel as i32,
                    (m.roughness as f32).to_bits() as i32,
                ),
            }
        })
        .collect()
}
