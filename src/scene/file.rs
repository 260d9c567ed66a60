//! The scene file exactly as written (TOML, serde): every key, its span in the
//! file, nothing checked beyond its type. `super::load` turns this into a `Scene`.

use serde::Deserialize;
use toml::Spanned;

pub type S<T> = Spanned<T>;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// `gltf = "file.glb"`: import a whole glTF scene.
    pub scene: Option<S<SceneSection>>,
    /// Required, but with a `[scene] gltf` that has a camera.
    pub camera: Option<S<CameraFile>>,
    #[serde(default)]
    pub render: RenderFile,
    pub environment: Option<S<EnvironmentFile>>,
    #[serde(default, rename = "light")]
    pub lights: Vec<S<LightFile>>,
    #[serde(default, rename = "object")]
    pub objects: Vec<S<ObjectFile>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSection {
    pub gltf: S<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    pub eye: S<[f64; 3]>,
    pub target: S<[f64; 3]>,
    pub up: Option<S<[f64; 3]>>,
    pub fov_y: Option<S<f64>>,
    pub animate: Option<S<CameraAnimateFile>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraAnimateFile {
    pub orbit: Option<S<OrbitFile>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnimateFile {
    pub spin: Option<S<SpinFile>>,
    pub bob: Option<S<BobFile>>,
    pub orbit: Option<S<OrbitFile>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpinFile {
    pub axis: S<[f64; 3]>,
    pub period: S<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BobFile {
    pub amplitude: S<f64>,
    pub period: S<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrbitFile {
    pub center: Option<S<[f64; 3]>>,
    pub axis: Option<S<[f64; 3]>>,
    pub period: S<f64>,
    pub phase: Option<S<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderFile {
    pub width: Option<S<i64>>,
    pub height: Option<S<i64>>,
    pub ssaa: Option<S<i64>>,
    /// A size, or "auto".
    pub cube_size: Option<S<toml::Value>>,
    pub bounces: Option<S<i64>>,
    pub strategy: Option<S<String>>,
    pub lookup: Option<S<String>>,
    pub converge: Option<S<f64>>,
    pub planar_scale: Option<S<f64>>,
    pub texel_pixels: Option<S<f64>>,
    /// `{ faces = N }`: at most N probe faces rendered a frame.
    pub probe_budget: Option<S<BudgetFile>>,
    /// Stops applied before the tone map of an 8-bit output.
    pub exposure: Option<S<f64>>,
    pub tonemap: Option<S<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BudgetFile {
    pub faces: S<i64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentFile {
    pub color: Option<S<[f64; 3]>>,
    pub equirect: Option<S<String>>,
    pub faces: Option<S<Vec<String>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightFile {
    pub kind: S<String>,
    pub direction: Option<S<[f64; 3]>>,
    pub position: Option<S<[f64; 3]>>,
    pub color: Option<S<[f64; 3]>>,
    pub intensity: Option<S<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    pub name: Option<S<String>>,
    pub mesh: S<String>,
    pub translate: Option<S<[f64; 3]>>,
    pub rotate: Option<S<[f64; 3]>>,
    pub scale: Option<S<ScaleFile>>,
    /// Required, but for a mesh file that brings its own materials (OBJ
    /// with `.mtl`, glTF), which this then overrides.
    pub material: Option<S<MaterialFile>>,
    pub animate: Option<S<AnimateFile>>,
    pub probe: Option<S<ProbeFile>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeFile {
    pub box_min: Option<S<[f64; 3]>>,
    pub box_max: Option<S<[f64; 3]>>,
    pub update: Option<S<UpdateFile>>,
    pub slice: Option<S<String>>,
    pub kind: Option<S<String>>,
    /// `self = "auto" | "on" | "off"`: trace the mirror's own mesh first.
    #[serde(rename = "self")]
    pub self_trace: Option<S<String>>,
    /// `center = "auto" | "bounds"`: where a cube probe is rendered from.
    pub center: Option<S<String>>,
}

/// `update = "on-change" | "always" | "once"` or `update = { every = N }`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum UpdateFile {
    Named(String),
    Every(EveryFile),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EveryFile {
    pub every: i64,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(untagged)]
pub enum ScaleFile {
    Uniform(f64),
    PerAxis([f64; 3]),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialFile {
    pub kind: S<String>,
    pub color: Option<S<[f64; 3]>>,
    pub texture: Option<S<String>>,
    pub tint: Option<S<[f64; 3]>>,
    /// Mirrors: GGX roughness, 0..=1 (alpha = roughness squared).
    pub roughness: Option<S<f64>>,
    /// Mirrors: Schlick's Fresnel with F0 = tint.
    pub fresnel: Option<S<bool>>,
}
