//! cubeflect: dynamic cubemap reflections on raw Vulkan.
//!
//! Data flows one way: a scene file becomes a validated [`scene::Scene`], the
//! scene a [`render::plan::FramePlan`] (what to draw this frame), the plan
//! recorded command buffers, and those an image.

#![warn(rust_2018_idioms, trivial_casts, unused_qualifications)]

pub mod error;
pub mod output;
pub mod render;
pub mod scene;
pub mod vk;

pub use error::{Error, Result};

use output::LinearImage;
use render::Renderer;
use scene::{RenderOverrides, Scene};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use vk::{Device, DeviceOptions};

/// True when `CUBEFLECT_VALIDATE` asks for the validation layer.
pub fn validation_from_env() -> bool {
    std::env::var("CUBEFLECT_VALIDATE").is_ok_and(|v| !v.is_empty() && v != "0")
}

/// Renders one frame of `scene` on `device` and returns it at the output size.
pub fn render_scene(device: &Arc<Device>, scene: &Scene) -> Result<LinearImage> {
    let mut renderer = Renderer::new(device, scene)?;
    let frame = renderer.render(scene)?;
    Ok(LinearImage::downsample(
        frame.width,
        frame.height,
        &frame.rgba,
        scene.render.ssaa,
    ))
}

/// What `render_file` did.
#[derive(Debug, Clone)]
pub struct RenderReport {
    pub out: PathBuf,
    pub width: u32,
    pub height: u32,
    pub probes: usize,
    pub faces: usize,
    pub seconds: f64,
}

/// The output path for a scene when none is given: its stem + `.png`, here.
pub fn default_output(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    PathBuf::from(format!("{stem}.png"))
}

/// Refuses an output path that cannot be written before any work is done.
pub fn check_output_path(out: &Path) -> Result<()> {
    if out.is_dir() {
        return Err(Error::BadInput(format!(
            "--out {}: is a folder, expected a .png file path",
            out.display()
        )));
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(Error::BadInput(format!(
                "--out {}: folder {} does not exist",
                out.display(),
                dir.display()
            )));
        }
    }
    Ok(())
}

/// The `cubeflect render` command: scene file in, PNG out.
pub fn render_file(
    scene_path: &Path,
    overrides: &RenderOverrides,
    out: &Path,
    validation: bool,
) -> Result<RenderReport> {
    let start = std::time::Instant::now();
    check_output_path(out)?;
    let scene = Scene::load(scene_path, overrides)?;
    let device = Device::new(&DeviceOptions { validation })?;
    let mut renderer = Renderer::new(&device, &scene)?;
    let frame = renderer.render(&scene)?;
    let image = LinearImage::downsample(frame.width, frame.height, &frame.rgba, scene.render.ssaa);
    output::write_png_atomic(&image.to_srgb8(), out)?;
    device.check_validation()?;
    Ok(RenderReport {
        out: out.to_path_buf(),
        width: image.width,
        height: image.height,
        probes: renderer.plan().probes.len(),
        faces: frame.faces_rendered,
        seconds: start.elapsed().as_secs_f64(),
    })
}
