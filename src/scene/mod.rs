//! Plain scene data: a scene file is read, checked and turned into a `Scene`
//! with f64 world transforms, loaded meshes and decoded textures. No Vulkan here.

pub mod animate;
mod build;
pub mod env;
mod error;
mod file;
pub mod import;
pub mod lod;
mod mesh;
mod self_sight;
mod settings;
mod texture;

pub use animate::{Animation, Bob, Orbit, Spin};
pub use env::{EnvTexels, Environment, EnvironmentImage, ShIrradiance, MAX_HALF};
pub use error::SceneError;
pub use mesh::{Aabb, Mesh, Vertex, PLANE_TOLERANCE};
pub use self_sight::{SelfSight, CONVEX_TOLERANCE};
pub use settings::{
    Display, Lookup, RenderOrigins, RenderOverrides, RenderSettings, Strategy, ToneMap, AUTO_CUBE_MAX, AUTO_CUBE_MIN,
    DEFAULT_TEXEL_PIXELS, MAX_EXPOSURE, MAX_PLANAR_SCALE, MAX_PROBE_BUDGET, MAX_TEXEL_PIXELS, MIN_PROBE_BUDGET,
};
pub use texture::Texture;

use glam::{DMat4, DQuat, DVec3, EulerRot};
use std::path::PathBuf;

/// Largest image side a scene or the command line may ask for at all. Beyond any
/// device's limits on purpose: the device's own limit is checked (and named in
/// the message) when the renderer is created.
pub const MAX_IMAGE_SIDE: u32 = 65536;
/// Largest supersampling factor.
pub const MAX_SSAA: u32 = 8;
/// Most mirror bounces a scene may ask for (the classic algorithm stops near 18).
pub const MAX_BOUNCES: u32 = 32;

/// A validated scene: everything finite, every asset loaded.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scene file; assets resolve relative to its folder.
    pub path: PathBuf,
    pub camera: Camera,
    pub render: RenderSettings,
    pub environment: Environment,
    /// The environment's irradiance, projected once at load (lambert ambient).
    pub ambient: ShIrradiance,
    pub lights: Vec<Light>,
    pub objects: Vec<Object>,
    pub meshes: Vec<Mesh>,
    pub textures: Vec<Texture>,
    /// The time, in seconds, that transforms and the eye are posed at.
    pub time: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Where the eye is at the scene's current time.
    pub eye: DVec3,
    pub target: DVec3,
    pub up: DVec3,
    /// Vertical field of view in degrees.
    pub fov_y: f64,
    /// The eye as written in the file, before any orbit.
    pub base_eye: DVec3,
    /// The eye orbits about this line; the target stays.
    pub orbit: Option<Orbit>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    /// `direction` is the way the light travels (normalised).
    Directional {
        direction: DVec3,
        radiance: DVec3,
    },
    Point {
        position: DVec3,
        intensity: DVec3,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaterialKind {
    Unlit,
    Lambert,
    Mirror,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    pub kind: MaterialKind,
    /// Unlit: the colour seen; lambert: albedo. Linear RGB.
    pub color: DVec3,
    /// Index into `Scene::textures`.
    pub texture: Option<usize>,
    /// Mirror: reflected light is multiplied by this (with `fresnel`: the
    /// reflectance at normal incidence, F0).
    pub tint: DVec3,
    /// Mirror: GGX microfacet roughness, 0 (a perfect mirror) to 1; the
    /// distribution's alpha is its square.
    pub roughness: f64,
    /// Mirror: Schlick's approximation F0 + (1 - F0)(1 - cos)^5, F0 = tint;
    /// false: the reflectance is `tint` at every angle.
    pub fresnel: bool,
}

impl Material {
    /// A perfect mirror with no Fresnel: the reflection is `tint` times
    /// exactly what the reflected ray sees.
    pub fn is_perfect_mirror(&self) -> bool {
        self.roughness == 0.0 && !self.fresnel
    }
}

#[derive(Debug, Clone)]
pub struct Object {
    pub name: String,
    /// Index into `Scene::meshes`.
    pub mesh: usize,
    /// Object to world at the scene's current time, in f64: without motion
    /// T * Rz * Ry * Rx * S, with it Orbit(t) * Bob(t) * T * Spin(t) * Rz * Ry * Rx * S.
    pub object_to_world: DMat4,
    pub material: Material,
    /// World-space bounds of the transformed mesh at the current time.
    pub bounds: Aabb,
    pub translate: DVec3,
    /// Rz * Ry * Rx * S.
    pub rotate_scale: DMat4,
    pub animation: Animation,
    /// Object-space bounds of the mesh.
    pub mesh_bounds: Aabb,
    /// Mirrors: the proxy box of `lookup = "box"` (None: the scene's bounds).
    pub probe_box: Option<Aabb>,
    /// Mirrors: when the probe is re-rendered.
    pub probe_update: ProbeUpdate,
    /// Mirrors: a cube probe or a planar one (`[object.probe] kind`).
    pub probe_kind: ProbeKind,
    /// Mirrors: whether the mesh can show itself in its own reflection
    /// (`Mesh::self_sight`), which the probe lookups do not draw; None for
    /// other materials.
    pub self_sight: Option<SelfSight>,
    /// Mirrors: whether a probe lookup first traces the reflected ray
    /// against the mirror's own mesh (`[object.probe] self`; "auto": when
    /// `self_sight` says it may see itself).
    pub self_trace: bool,
    /// Mirrors: where its cube probe is rendered from (`[object.probe] center`).
    pub probe_center: ProbeCenter,
}

/// `[object.probe] center`: where a mirror's cube probe is rendered from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ProbeCenter {
    /// With lookups "hybrid", "box" and "distance", a closed convex
    /// mirror's probe moves from its bounds' centre toward the camera,
    /// inside the mirror (the plan's `cube_probe_centre`); else the bounds'
    /// centre.
    #[default]
    Auto,
    /// Always the centre of the mirror's bounds.
    Bounds,
}

/// `[object.probe] kind`: what kind of probe a mirror gets.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ProbeKind {
    /// Planar when the mesh is flat and its normals are the plane's, else a cube.
    #[default]
    Auto,
    Cube,
    /// The scene rendered once from the camera mirrored in the mesh's plane.
    Planar,
}

/// When a mirror's probe is re-rendered (`[object.probe] update`, `slice`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ProbeUpdate {
    pub mode: UpdateMode,
    /// `slice = "faces"`: after its first render, one face a frame in turn.
    pub slice_faces: bool,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum UpdateMode {
    /// When anything it shows may have changed (the default).
    #[default]
    OnChange,
    /// Every frame.
    Always,
    /// The first frame only.
    Once,
    /// Every N frames (frame 0, N, 2N, ...).
    Every(u32),
}

impl Object {
    pub fn is_reflector(&self) -> bool {
        self.material.kind == MaterialKind::Mirror
    }

    fn set_time(&mut self, t: f64) {
        self.object_to_world = self.animation.object_to_world(t, self.translate, self.rotate_scale);
        self.bounds = self.mesh_bounds.transformed(&self.object_to_world);
    }
}

impl Scene {
    /// Union of every object's world bounds (empty scenes: a unit box at the origin).
    pub fn bounds(&self) -> Aabb {
        self.objects
            .iter()
            .map(|o| o.bounds)
            .reduce(|a, b| a.union(&b))
            .unwrap_or(Aabb {
                min: DVec3::splat(-1.0),
                max: DVec3::splat(1.0),
            })
    }

    /// Poses every object and the eye at time `t` (seconds).
    pub fn set_time(&mut self, t: f64) {
        self.time = t;
        for o in &mut self.objects {
            o.set_time(t);
        }
        self.camera.eye = self
            .camera
            .orbit
            .map_or(self.camera.base_eye, |o| o.at(t).transform_point3(self.camera.base_eye));
    }

    /// True when anything moves.
    pub fn is_animated(&self) -> bool {
        self.camera.orbit.is_some() || self.objects.iter().any(|o| !o.animation.is_still())
    }

    pub fn reflectors(&self) -> impl Iterator<Item = usize> + '_ {
        self.objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.is_reflector())
            .map(|(i, _)| i)
    }
}

/// `T * Rz * Ry * Rx * S` with angles in degrees.
pub fn object_to_world(translate: DVec3, rotate_deg: DVec3, scale: DVec3) -> DMat4 {
    let r = DQuat::from_euler(
        EulerRot::ZYX,
        rotate_deg.z.to_radians(),
        rotate_deg.y.to_radians(),
        rotate_deg.x.to_radians(),
    );
    DMat4::from_scale_rotation_translation(scale, r, translate)
}

#[cfg(test)]
mod tests;
