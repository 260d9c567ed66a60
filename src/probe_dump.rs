//! `cubeflect render --dump-probes DIR`: every probe's faces (a cube's six,
//! a planar probe's one image) as each round left them, as OpenEXR (linear,
//! 32-bit float), so a user can look at what a probe holds.
//!
//! Files are `probeNN_OBJECT_roundR_F_SIDE.exr` (a planar probe's one
//! image: `probeNN_OBJECT_roundR_planar.exr`): NN the probe's index in the
//! plan, OBJECT the reflector's name (characters other than letters, digits,
//! `-` and `_` become `_`), R the bounce round that rendered it (every round
//! that rendered the probe: the frame is rendered a round at a time and the
//! probes read back after each, `Renderer::capture_rounds`), F the face in
//! Vulkan's order (0 to 5) and SIDE
//! its name (`px nx py ny pz nz` for +X, -X, +Y, -Y, +Z, -Z). Rows run from
//! the face image's first row, as `samplerCube` reads it. Where the lookup
//! keeps a distance (`distance`, `hybrid`) a second file, `..._distance.exr`,
//! holds the distance from the probe's centre in scene units in all three
//! channels (+inf where only the environment was drawn). A planar probe's
//! image has the main view's rows (texel (x, y) is what pixel (x, y) of the
//! supersampled main view samples, at `planar_scale` 1), and always its
//! distances, from its camera (the eye mirrored in the mirror's plane).

use crate::error::{Error, Result};
use crate::output::{write_exr_atomic, LinearImage};
use crate::render::{Frame, Renderer};
use crate::scene::{Lookup, Scene};
use std::path::{Path, PathBuf};

/// The faces' names in Vulkan's cube order.
pub const FACE_NAMES: [&str; 6] = ["px", "nx", "py", "ny", "pz", "nz"];

/// One image to write: its file name and its linear texels.
pub struct Dumped {
    pub name: String,
    pub image: LinearImage,
}

/// Every probe of `frame` (rendered with `Renderer::capture_rounds`) as
/// each round left it.
pub fn read(renderer: &Renderer, scene: &Scene, frame: &Frame) -> Result<Vec<Dumped>> {
    let bounds = scene.bounds();
    // The probes' alpha is distance in units of the scene's diagonal
    // (glsl/include/mesh_fragment.glsl, gpu_scene::view).
    let diagonal = (bounds.max - bounds.min).length().max(1e-6) as f32;
    let keeps_distance = matches!(scene.render.lookup, Lookup::Distance | Lookup::Hybrid);
    let mut out = Vec::new();
    let probes = &renderer.plan().probes;
    for rp in &frame.round_probes {
        let object = &scene.objects[probes[rp.probe].reflector].name;
        let stem = format!("probe{:02}_{}_round{}", rp.probe, file_safe(object), rp.round);
        let (width, height) = rp.size;
        for (f, texels) in rp.faces.iter().enumerate() {
            let name = if rp.planar {
                format!("{stem}_planar")
            } else {
                format!("{stem}_{f}_{}", FACE_NAMES[f])
            };
            let rgb = texels.chunks_exact(4).map(|t| [t[0], t[1], t[2]]).collect();
            out.push(Dumped {
                name: format!("{name}.exr"),
                image: LinearImage { width, height, rgb },
            });
            // A planar probe keeps its distances whatever the lookup: other
            // views march through it (src/render/gpu/planar.rs).
            if keeps_distance || rp.planar {
                let rgb = texels
                    .chunks_exact(4)
                    .map(|t| {
                        // The sky writes 65504 (the largest half): nothing there.
                        let d = if t[3] >= 65504.0 {
                            f32::INFINITY
                        } else {
                            t[3].abs() * diagonal
                        };
                        [d; 3]
                    })
                    .collect();
                out.push(Dumped {
                    name: format!("{name}_distance.exr"),
                    image: LinearImage { width, height, rgb },
                });
            }
        }
    }
    Ok(out)
}

/// Writes the images into `dir` (created if missing), each atomically.
pub fn write(dumps: &[Dumped], dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::with_capacity(dumps.len());
    for d in dumps {
        let path = dir.join(&d.name);
        write_exr_atomic(&d.image, &path)?;
        written.push(path);
    }
    Ok(written)
}

fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}
