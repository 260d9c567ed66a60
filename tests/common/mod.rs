//! Shared by the GPU tests: a validated device, scene rendering, and golden
//! image comparison. Every GPU test runs with VK_LAYER_KHRONOS_validation on and
//! fails on any message; with no Vulkan device it fails, saying why.
#![allow(dead_code)]

pub mod xvfb;

use cubeflect::output::LinearImage;
use cubeflect::render::Frame;
use cubeflect::render::Renderer;
use cubeflect::scene::{Lookup, RenderOverrides, Scene};
use cubeflect::vk::{Device, DeviceOptions};
use glam::DVec3;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the `cubeflect` binary with `args` in `cwd`, validation on
/// (CUBEFLECT_VALIDATE=1: any message fails the command).
pub fn cubeflect(args: &[&str], cwd: &Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_cubeflect"))
        .args(args)
        .current_dir(cwd)
        .env("CUBEFLECT_VALIDATE", "1")
        .output()
        .expect("run cubeflect")
}

/// The reference of `scene` at `spp`, validation checked.
pub fn trace(scene: &Scene, spp: u32) -> LinearImage {
    let device = device();
    let r = cubeflect::reference::render_reference(&device, scene, spp).unwrap_or_else(|e| panic!("{e}"));
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    r.image
}

pub fn device() -> Arc<Device> {
    match Device::new(&DeviceOptions {
        validation: true,
        ..Default::default()
    }) {
        Ok(d) => d,
        Err(e) => panic!("GPU tests need a Vulkan device with the validation layer (run scripts/setup.sh): {e}"),
    }
}

pub fn small() -> RenderOverrides {
    RenderOverrides {
        width: Some(160),
        height: Some(120),
        ssaa: Some(1),
        cube_size: Some(64),
        ..Default::default()
    }
}

pub fn load(path: &Path, overrides: &RenderOverrides) -> Scene {
    Scene::load(path, overrides).unwrap_or_else(|e| panic!("{e}"))
}

pub fn scene_text(name: &str, text: &str, overrides: &RenderOverrides) -> Scene {
    Scene::parse(&repo().join("scenes").join(name), text, overrides).unwrap_or_else(|e| panic!("{e}"))
}

/// `scene`'s ray-traced reference at `spp` samples a pixel on `device`
/// (validation checked): its 8-bit sRGB picture and its own mask of mirror
/// pixels, to score other pictures against inside the mirrors.
pub fn reference_in_mirrors(device: &Arc<Device>, scene: &Scene, spp: u32) -> (image::RgbImage, image::RgbImage) {
    let reference = cubeflect::reference::render_reference(device, scene, spp).unwrap_or_else(|e| panic!("{e}"));
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    (reference.image.to_srgb8(), reference.mirror_mask())
}

/// Renders with validation on; any validation message fails the test.
pub fn render(scene: &Scene) -> LinearImage {
    let device = device();
    let image =
        cubeflect::render_scene(&device, scene).unwrap_or_else(|e| panic!("render {}: {e}", scene.path.display()));
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    image
}

pub fn render_with_renderer(scene: &Scene) -> (Arc<Device>, Renderer, LinearImage) {
    let device = device();
    let mut renderer = Renderer::new(&device, scene).unwrap_or_else(|e| panic!("{e}"));
    let frame = renderer.render(scene).unwrap_or_else(|e| panic!("{e}"));
    let image = frame.image();
    (device, renderer, image)
}

/// A pinhole model of the scene's camera for the tests' own geometry,
/// computed independently of the renderer.
pub struct Pinhole {
    eye: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan_half: f64,
    aspect: f64,
    width: u32,
    height: u32,
}

impl Pinhole {
    pub fn new(scene: &Scene) -> Pinhole {
        let c = &scene.camera;
        let forward = (c.target - c.eye).normalize();
        let right = forward.cross(c.up).normalize();
        let up = right.cross(forward);
        Pinhole {
            eye: c.eye,
            forward,
            right,
            up,
            tan_half: (c.fov_y.to_radians() * 0.5).tan(),
            aspect: scene.render.width as f64 / scene.render.height as f64,
            width: scene.render.width,
            height: scene.render.height,
        }
    }

    pub fn eye(&self) -> DVec3 {
        self.eye
    }

    /// The ray through the centre of pixel (x, y), row 0 at the top.
    pub fn ray(&self, x: u32, y: u32) -> DVec3 {
        self.ray_through(x as f64 + 0.5, y as f64 + 0.5)
    }

    /// The ray through image point (px, py) in pixels from the top-left corner.
    pub fn ray_through(&self, px: f64, py: f64) -> DVec3 {
        let sx = (2.0 * px / self.width as f64 - 1.0) * self.tan_half * self.aspect;
        let sy = (1.0 - 2.0 * py / self.height as f64) * self.tan_half;
        (self.forward + self.right * sx + self.up * sy).normalize()
    }
}

/// Whether the segment o + t d, t in [0, t_max], meets the box [lo, hi]
/// (slabs; t_max infinite: the ray).
pub fn meets_box(o: DVec3, d: DVec3, (lo, hi): (DVec3, DVec3), t_max: f64) -> bool {
    let (a, b) = ((lo - o) / d, (hi - o) / d);
    a.min(b).max_element().max(0.0) <= a.max(b).min_element().min(t_max)
}

/// Distance along the unit ray to a sphere, if it hits.
pub fn hit_sphere(origin: DVec3, dir: DVec3, centre: DVec3, radius: f64) -> Option<f64> {
    let oc = origin - centre;
    let b = oc.dot(dir);
    let c = oc.length_squared() - radius * radius;
    let disc = b * b - c;
    (disc >= 0.0).then(|| -b - disc.sqrt()).filter(|t| *t > 0.0)
}

pub fn reflect(d: DVec3, n: DVec3) -> DVec3 {
    d - n * (2.0 * d.dot(n))
}

/// Compares with tests/golden/NAME.png: a pixel differs when any channel is off
/// by more than `threshold` (of 255); at most `allowed` of the pixels may differ.
/// CUBEFLECT_BLESS=1 writes the golden instead. On failure the actual image and
/// a diff go to target/golden-failures/.
pub fn assert_golden(name: &str, image: &LinearImage, threshold: u8, allowed: f64) {
    let actual = image.to_srgb8();
    let golden_path = repo().join("tests/golden").join(format!("{name}.png"));
    if std::env::var("CUBEFLECT_BLESS").is_ok_and(|v| v == "1") {
        actual.save(&golden_path).unwrap();
        return;
    }
    let golden = match image::open(&golden_path) {
        Ok(g) => g.to_rgb8(),
        Err(e) => panic!(
            "{}: {e} (CUBEFLECT_BLESS=1 cargo test writes it)",
            golden_path.display()
        ),
    };
    assert_eq!(
        golden.dimensions(),
        actual.dimensions(),
        "{name}: size differs from the golden"
    );
    let mut diff = image::RgbImage::new(actual.width(), actual.height());
    let mut differing = 0usize;
    let mut worst = 0u8;
    for (x, y, a) in actual.enumerate_pixels() {
        let g = golden.get_pixel(x, y);
        let d = (0..3).map(|c| a[c].abs_diff(g[c])).max().unwrap();
        worst = worst.max(d);
        if d > threshold {
            differing += 1;
            diff.put_pixel(x, y, image::Rgb([255, 0, 255]));
        } else {
            diff.put_pixel(x, y, image::Rgb([d * 8, d * 8, d * 8]));
        }
    }
    let total = (actual.width() * actual.height()) as usize;
    if differing as f64 > allowed * total as f64 {
        let dir = repo().join("target/golden-failures");
        std::fs::create_dir_all(&dir).unwrap();
        actual.save(dir.join(format!("{name}.actual.png"))).unwrap();
        diff.save(dir.join(format!("{name}.diff.png"))).unwrap();
        panic!(
            "{name}: {differing} of {total} pixels differ from {} by more than {threshold}/255 (worst {worst}); allowed {:.2}%. Actual and diff in {}",
            golden_path.display(),
            allowed * 100.0,
            dir.display()
        );
    }
}

/// The largest difference of any channel between two pictures, in sRGB 8-bit.
pub fn max_difference(a: &LinearImage, b: &LinearImage) -> u8 {
    let (a, b) = (a.to_srgb8(), b.to_srgb8());
    a.pixels()
        .zip(b.pixels())
        .flat_map(|(p, q)| (0..3).map(move |c| p[c].abs_diff(q[c])))
        .max()
        .unwrap_or(0)
}

/// One frame of `scene` with `lookup`, by a new renderer, validation on.
pub fn frame_with(scene: &Scene, lookup: Lookup) -> Frame {
    let mut s = scene.clone();
    s.render.lookup = lookup;
    let device = device();
    let mut renderer = Renderer::new(&device, &s).unwrap_or_else(|e| panic!("{e}"));
    let frame = renderer.render(&s).unwrap_or_else(|e| panic!("{e}"));
    device.check_validation().unwrap_or_else(|e| panic!("{e}"));
    frame
}

/// scenes/orbit.toml (mirrors and objects that move) at the small size.
pub fn orbit() -> Scene {
    load(&repo().join("scenes/orbit.toml"), &small())
}

/// What the validation layer said up to and including the device's
/// destruction (where it names every object never destroyed).
pub fn messages_after_drop(device: Arc<Device>) -> Vec<String> {
    let sink = device.validation_sink();
    assert_eq!(Arc::strong_count(&device), 1, "the test holds the last reference");
    drop(device);
    let m = sink.lock().unwrap().clone();
    m
}

/// Says in the test log that part of a test did not run here, and why
/// (past libtest's capture, so a passing run shows it too).
pub fn skipped(why: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "SKIPPED: {why}");
}
