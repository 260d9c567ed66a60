//! Meshes that bring their own materials: OBJ files with their `.mtl`
//! (through tobj) and glTF 2.0 files (through the `gltf` crate). Each file
//! becomes parts, a mesh and the material the file gives it; the scene's
//! own `[object.material]`, where given, overrides every part's.
//!
//! The mapping onto cubeflect's three materials, the same for both formats
//! in spirit (README, "Scenes from other tools"):
//! - OBJ: `illum` 3 or 5 → mirror, tint `Ks` (white when absent), Fresnel
//!   for 5 (its "Fresnel on"); else a non-zero `Ke` → unlit of colour `Ke`;
//!   else lambert of albedo `Kd` times `map_Kd`.
//! - glTF: a non-zero emissive factor → unlit of that colour; else
//!   metallic ≥ 0.5 → mirror with the roughness factor, F0 = base colour,
//!   Fresnel on; else lambert of albedo base colour factor × texture.
//!
//! What cannot be mapped is said once per material, as a warning naming it.

use super::mesh::{compute_normals, normalize_normals, Mesh, Vertex};
use super::{Light, MaterialKind, Texture};
use glam::{DMat3, DMat4, DVec3};
use std::path::{Path, PathBuf};

/// A material as a mesh file gives it, before textures are loaded.
#[derive(Debug, Clone)]
pub struct FileMaterial {
    /// Its name in the file (or "material N").
    pub name: String,
    pub kind: MaterialKind,
    /// Unlit: the colour seen; lambert: albedo (linear).
    pub color: DVec3,
    pub texture: Option<FileTexture>,
    /// Mirror: tint (F0 with `fresnel`).
    pub tint: DVec3,
    pub roughness: f64,
    pub fresnel: bool,
    /// What the mapping left out, one line each.
    pub ignored: Vec<String>,
}

impl FileMaterial {
    fn new(name: String) -> FileMaterial {
        FileMaterial {
            name,
            kind: MaterialKind::Lambert,
            color: DVec3::ONE,
            texture: None,
            tint: DVec3::ONE,
            roughness: 0.0,
            fresnel: false,
            ignored: Vec::new(),
        }
    }
}

#[derive(Debug, Clone)]
pub enum FileTexture {
    /// A file beside the mesh file (OBJ `map_Kd`, a glTF image's URI).
    Path(PathBuf),
    /// A glTF image, decoded (from a file beside it, a `.glb` buffer or a
    /// data URI); `image` is its index in the file, which materials that
    /// share it name alike.
    Decoded { image: usize, texture: Texture },
}

impl FileMaterial {
    /// Refuses colours no TOML material could have: negative or not finite.
    fn check(&self) -> Result<(), String> {
        for (what, c) in [("colour", self.color), ("tint", self.tint)] {
            if !c.is_finite() || c.min_element() < 0.0 {
                return Err(format!(
                    "material \"{}\": its {what} {:?} must be finite and not negative",
                    self.name,
                    c.to_array()
                ));
            }
        }
        if !(0.0..=1.0).contains(&self.roughness) {
            return Err(format!(
                "material \"{}\": roughness {} is not between 0 and 1",
                self.name, self.roughness
            ));
        }
        Ok(())
    }
}

/// One mesh of a file and the material the file gives it (None: none).
#[derive(Debug, Clone)]
pub struct Part {
    /// The part's name in messages and object names: the material's (OBJ)
    /// or the node's and primitive's (glTF).
    pub name: String,
    pub mesh: Mesh,
    pub material: Option<FileMaterial>,
}

fn linear(c: [f32; 3]) -> DVec3 {
    DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)
}

/// An OBJ file split by material: one part per material its faces use
/// (faces with none make a part without one). Fails naming the problem
/// when the file, or the material library its faces need, cannot be read.
pub fn obj_parts(path: &Path) -> Result<Vec<Part>, String> {
    let (models, materials) =
        tobj::load_obj(path, &tobj::GPU_LOAD_OPTIONS).map_err(|e| format!("cannot read OBJ: {e}"))?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let mut ids: Vec<Option<usize>> = models.iter().map(|m| m.mesh.material_id).collect();
    ids.sort();
    ids.dedup();
    // No `mtllib` reads as an empty library; one that cannot be read is an
    // error here (the scene gave no material of its own to fall back on).
    let materials = materials.map_err(|e| format!("cannot read its material library (mtllib): {e}"))?;
    let mut parts = Vec::with_capacity(ids.len());
    for id in ids {
        let group: Vec<&tobj::Model> = models.iter().filter(|m| m.mesh.material_id == id).collect();
        let material = match id {
            None => None,
            Some(i) => Some(obj_material(
                materials
                    .get(i)
                    .ok_or_else(|| format!("a face uses material {i}, which its library does not define"))?,
                dir,
            )),
        };
        if let Some(m) = &material {
            m.check()?;
        }
        let name = material.as_ref().map_or("no material".to_string(), |m| m.name.clone());
        let what = format!("material \"{name}\"");
        let mesh = Mesh::of_obj_models(format!("{}#{name}", path.display()), &group, &what)?;
        parts.push(Part { name, mesh, material });
    }
    Ok(parts)
}

fn obj_material(m: &tobj::Material, dir: &Path) -> FileMaterial {
    let mut f = FileMaterial::new(m.name.clone());
    let illum = m.illumination_model;
    let emissive = m.emissive.map(linear).filter(|e| e.max_element() > 0.0);
    if matches!(illum, Some(3) | Some(5)) {
        f.kind = MaterialKind::Mirror;
        f.tint = m.specular.map_or(DVec3::ONE, linear);
        f.fresnel = illum == Some(5);
        if m.diffuse_texture.is_some() {
            f.ignored.push("map_Kd (a mirror takes no texture)".into());
        }
    } else if let Some(e) = emissive {
        f.kind = MaterialKind::Unlit;
        f.color = e;
        if m.diffuse_texture.is_some() {
            f.ignored.push("map_Kd (an emitter shows Ke alone)".into());
        }
    } else {
        f.color = m.diffuse.map_or(DVec3::ONE, linear);
        f.texture = m
            .diffuse_texture
            .as_ref()
            .map(|t| FileTexture::Path(dir.join(t.trim())));
        if m.specular.is_some_and(|s| s.iter().any(|&c| c > 0.0)) {
            f.ignored
                .push("Ks (lambert has no highlight; illum 3 or 5 makes a mirror)".into());
        }
    }
    for (what, given) in [
        ("map_Bump / norm", m.normal_texture.is_some()),
        ("map_Ks", m.specular_texture.is_some()),
        ("map_Ns", m.shininess_texture.is_some()),
        ("map_d", m.dissolve_texture.is_some()),
        ("d below 1 (transparency)", m.dissolve.is_some_and(|d| d < 1.0)),
    ] {
        if given {
            f.ignored.push(what.into());
        }
    }
    if let Some(i) = illum.filter(|i| !matches!(i, 0..=3 | 5)) {
        f.ignored
            .push(format!("illum {i} (refraction and glass are not drawn)"));
    }
    f
}

/// A camera of a glTF file, in the file's world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FileCamera {
    pub eye: DVec3,
    /// Where the camera looks (its node's -Z).
    pub forward: DVec3,
    /// Its node's +Y.
    pub up: DVec3,
    /// Vertical field of view, degrees.
    pub fov_y: f64,
}

/// What a glTF file holds for cubeflect: its primitives as parts (node
/// transforms applied to their vertices), its perspective cameras and its
/// lights, in the order its default scene's nodes give them.
#[derive(Debug, Clone, Default)]
pub struct FileScene {
    pub parts: Vec<Part>,
    pub cameras: Vec<FileCamera>,
    /// KHR_lights_punctual lights, in the file's world (a directional
    /// light travels along its node's -Z).
    pub lights: Vec<Light>,
    /// What the import left out, one line each (said once, as a warning).
    pub ignored: Vec<String>,
}

/// A glTF 2.0 file's primitives as parts.
pub fn gltf_parts(path: &Path) -> Result<Vec<Part>, String> {
    let scene = gltf_scene(path)?;
    for line in &scene.ignored {
        log::warn!("{}: {line}", path.display());
    }
    Ok(scene.parts)
}

/// Reads a glTF 2.0 file (`.gltf` with its buffers and images, or `.glb`):
/// every mesh primitive of its default scene (or its first), its cameras
/// and lights. Fails naming the place for a truncated file, a missing
/// buffer or image, an index out of range or a primitive that is not
/// triangles.
pub fn gltf_scene(path: &Path) -> Result<FileScene, String> {
    // The files a .gltf names, checked first: the importer's own message
    // for a missing one does not say which.
    let gltf = gltf::Gltf::open(path).map_err(|e| format!("cannot read glTF: {e}"))?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let uris = gltf
        .buffers()
        .filter_map(|b| match b.source() {
            gltf::buffer::Source::Uri(u) => Some((format!("buffer {}", b.index()), u)),
            gltf::buffer::Source::Bin => None,
        })
        .chain(gltf.images().filter_map(|i| match i.source() {
            gltf::image::Source::Uri { uri, .. } => Some((format!("image {}", i.index()), uri)),
            gltf::image::Source::View { .. } => None,
        }));
    for (what, uri) in uris {
        if !uri.starts_with("data:") && !dir.join(uri).is_file() {
            return Err(format!(
                "{what}'s file \"{uri}\" not found: {}",
                dir.join(uri).display()
            ));
        }
    }
    let (doc, buffers, images) = gltf::import(path).map_err(|e| format!("cannot read glTF: {e}"))?;
    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or("the glTF file has no scene")?;
    let mut out = FileScene::default();
    let mut materials: Vec<Option<FileMaterial>> = vec![None; doc.materials().len()];
    let mut default_material = None;
    let mut stack: Vec<(gltf::Node<'_>, DMat4)> = scene.nodes().map(|n| (n, DMat4::IDENTITY)).collect();
    stack.reverse();
    while let Some((node, parent)) = stack.pop() {
        let local = DMat4::from_cols_array_2d(&node.transform().matrix().map(|c| c.map(f64::from)));
        let world = parent * local;
        if !world.is_finite() {
            return Err(format!("node {}: its transform is not finite", node_name(&node)));
        }
        let mut children: Vec<_> = node.children().map(|c| (c, world)).collect();
        children.reverse();
        stack.extend(children);
        if let Some(camera) = node.camera() {
            match camera.projection() {
                gltf::camera::Projection::Perspective(p) => out.cameras.push(FileCamera {
                    eye: world.transform_point3(DVec3::ZERO),
                    forward: world.transform_vector3(DVec3::NEG_Z).normalize(),
                    up: world.transform_vector3(DVec3::Y).normalize(),
                    fov_y: (p.yfov() as f64).to_degrees(),
                }),
                gltf::camera::Projection::Orthographic(_) => out
                    .ignored
                    .push(format!("camera of node {}: orthographic, not drawn", node_name(&node))),
            }
        }
        if let Some(light) = node.light() {
            let color = linear(light.color()) * light.intensity() as f64;
            if !color.is_finite() || color.min_element() < 0.0 {
                return Err(format!(
                    "light of node {}: colour x intensity {:?} must be finite and not negative",
                    node_name(&node),
                    color.to_array()
                ));
            }
            use gltf::khr_lights_punctual::Kind;
            match light.kind() {
                Kind::Directional => out.lights.push(Light::Directional {
                    direction: world.transform_vector3(DVec3::NEG_Z).normalize(),
                    radiance: color,
                }),
                Kind::Point => out.lights.push(Light::Point {
                    position: world.transform_point3(DVec3::ZERO),
                    intensity: color,
                }),
                Kind::Spot { .. } => {
                    out.ignored.push(format!(
                        "light of node {}: a spot light, drawn as a point light (no cone)",
                        node_name(&node)
                    ));
                    out.lights.push(Light::Point {
                        position: world.transform_point3(DVec3::ZERO),
                        intensity: color,
                    });
                }
            }
        }
        let Some(mesh) = node.mesh() else { continue };
        let count = mesh.primitives().len();
        for (k, primitive) in mesh.primitives().enumerate() {
            let mut name = node_name(&node);
            if count > 1 {
                name = format!("{name}.{k}");
            }
            let place = format!("node {name} (mesh {}, primitive {k})", mesh.index());
            let mesh = primitive_mesh(&primitive, &buffers, world, format!("{}#{name}", path.display()))
                .map_err(|e| format!("{place}: {e}"))?;
            let material = primitive.material();
            let file_material = match material.index() {
                Some(i) => materials[i]
                    .get_or_insert_with(|| gltf_material(&material, &images))
                    .clone(),
                None => default_material
                    .get_or_insert_with(|| gltf_material(&material, &images))
                    .clone(),
            };
            out.parts.push(Part {
                name,
                mesh,
                material: Some(file_material),
            });
        }
    }
    if out.parts.is_empty() {
        return Err("the glTF file's scene has no mesh".into());
    }
    // Names are unique: a second node of the same name gets its index.
    let mut seen = std::collections::HashMap::<String, usize>::new();
    for part in &mut out.parts {
        let n = seen.entry(part.name.clone()).or_insert(0);
        *n += 1;
        if *n > 1 {
            part.name = format!("{}~{}", part.name, *n);
        }
    }
    Ok(out)
}

fn node_name(node: &gltf::Node<'_>) -> String {
    node.name()
        .filter(|n| !n.trim().is_empty())
        .map_or_else(|| format!("node{}", node.index()), str::to_string)
}

/// One primitive as a mesh in the file's world (`world` applied: normals
/// by its inverse transpose, winding kept outward where it mirrors).
fn primitive_mesh(
    primitive: &gltf::Primitive<'_>,
    buffers: &[gltf::buffer::Data],
    world: DMat4,
    name: String,
) -> Result<Mesh, String> {
    if primitive.mode() != gltf::mesh::Mode::Triangles {
        return Err(format!("its mode is {:?}, not triangles", primitive.mode()));
    }
    let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<[f32; 3]> = reader.read_positions().ok_or("it has no POSITION")?.collect();
    let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(Iterator::collect);
    let uvs: Option<Vec<[f32; 2]>> = reader.read_tex_coords(0).map(|t| t.into_f32().collect());
    let count = positions.len();
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..count as u32).collect(),
    };
    if let Some(bad) = indices.iter().find(|&&i| i as usize >= count) {
        return Err(format!("index {bad} is out of range ({count} vertices)"));
    }
    if !indices.len().is_multiple_of(3) {
        return Err(format!("{} indices do not make whole triangles", indices.len()));
    }
    if normals.as_ref().is_some_and(|n| n.len() != count) || uvs.as_ref().is_some_and(|t| t.len() != count) {
        return Err("its attributes differ in length".into());
    }
    let linear_part = DMat3::from_mat4(world);
    let normal_matrix = linear_part.inverse().transpose();
    let mut vertices = Vec::with_capacity(count);
    for (i, p) in positions.iter().enumerate() {
        let q = world.transform_point3(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
        if !q.is_finite() {
            return Err(format!("vertex {i} has a non-finite position"));
        }
        let normal = normals.as_ref().map_or([0.0; 3], |n| {
            let m = normal_matrix * DVec3::new(n[i][0] as f64, n[i][1] as f64, n[i][2] as f64);
            m.normalize_or_zero().as_vec3().to_array()
        });
        vertices.push(Vertex {
            position: q.as_vec3().to_array(),
            normal,
            uv: uvs.as_ref().map_or([0.0; 2], |t| t[i]),
        });
    }
    let mut indices = indices;
    if linear_part.determinant() < 0.0 {
        for t in indices.chunks_exact_mut(3) {
            t.swap(1, 2);
        }
    }
    if normals.is_none() {
        compute_normals(&mut vertices, &indices);
    }
    normalize_normals(&mut vertices);
    if indices.is_empty() {
        return Err("it has no triangles".into());
    }
    Ok(Mesh::new(name, vertices, indices))
}

/// A glTF material onto cubeflect's (see the module's comment).
fn gltf_material(m: &gltf::Material<'_>, images: &[gltf::image::Data]) -> FileMaterial {
    let name = match (m.name(), m.index()) {
        (Some(n), _) => n.to_string(),
        (None, Some(i)) => format!("material {i}"),
        (None, None) => "the default material".to_string(),
    };
    let mut f = FileMaterial::new(name);
    let pbr = m.pbr_metallic_roughness();
    let base = pbr.base_color_factor();
    let base_rgb = DVec3::new(base[0] as f64, base[1] as f64, base[2] as f64);
    let emissive = linear(m.emissive_factor());
    if emissive.max_element() > 0.0 {
        f.kind = MaterialKind::Unlit;
        f.color = emissive;
        if pbr.base_color_texture().is_some() {
            f.ignored
                .push("baseColorTexture (an emitter shows its emissive factor alone)".into());
        }
    } else if pbr.metallic_factor() >= 0.5 {
        f.kind = MaterialKind::Mirror;
        f.tint = base_rgb;
        f.roughness = (pbr.roughness_factor() as f64).clamp(0.0, 1.0);
        f.fresnel = true;
        if pbr.base_color_texture().is_some() {
            f.ignored.push("baseColorTexture (a mirror takes no texture)".into());
        }
    } else {
        f.color = base_rgb;
        if let Some(info) = pbr.base_color_texture() {
            if info.tex_coord() != 0 {
                f.ignored.push(format!(
                    "baseColorTexture's TEXCOORD_{} (only set 0 is read)",
                    info.tex_coord()
                ));
            } else {
                let image = info.texture().source().index();
                match images.get(image).map(rgba8) {
                    Some(Ok(texture)) => f.texture = Some(FileTexture::Decoded { image, texture }),
                    Some(Err(e)) => f.ignored.push(format!("baseColorTexture ({e})")),
                    None => f.ignored.push("baseColorTexture (its image is missing)".into()),
                }
            }
        }
    }
    if base[3] < 1.0 || m.alpha_mode() != gltf::material::AlphaMode::Opaque {
        f.ignored.push("alpha (every surface is opaque)".into());
    }
    for (what, given) in [
        ("metallicRoughnessTexture", pbr.metallic_roughness_texture().is_some()),
        ("normalTexture", m.normal_texture().is_some()),
        ("occlusionTexture", m.occlusion_texture().is_some()),
        ("emissiveTexture", m.emissive_texture().is_some()),
    ] {
        if given {
            f.ignored.push(what.into());
        }
    }
    f
}

/// A decoded glTF image as an sRGB RGBA8 texture (base colour is sRGB).
fn rgba8(d: &gltf::image::Data) -> Result<Texture, String> {
    use gltf::image::Format;
    let n = (d.width * d.height) as usize;
    let px = &d.pixels;
    let rgba8: Vec<u8> = match d.format {
        Format::R8G8B8A8 => px.clone(),
        Format::R8G8B8 => px.chunks_exact(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect(),
        // Grey and alpha (the gltf crate's name for a two-channel image).
        Format::R8G8 => px.chunks_exact(2).flat_map(|p| [p[0], p[0], p[0], 255]).collect(),
        Format::R8 => px.iter().flat_map(|&v| [v, v, v, 255]).collect(),
        other => return Err(format!("its pixel format {other:?} is not 8-bit")),
    };
    if rgba8.len() != n * 4 {
        return Err("its pixels do not fill it".into());
    }
    Ok(Texture {
        path: PathBuf::from(format!("glTF image {}x{}", d.width, d.height)),
        width: d.width,
        height: d.height,
        rgba8,
    })
}
