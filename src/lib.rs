//! cubeflect: dynamic cubemap reflections on raw Vulkan.
//!
//! Data flows one way: a scene file becomes a validated [`scene::Scene`], the
//! scene a [`render::plan::FramePlan`] (what to draw this frame), the plan
//! recorded command buffers, and those an image. Layers, lowest first: `vk`
//! (Vulkan objects), `scene` (plain data), `gpu_scene` (what every renderer of a
//! scene needs on the GPU), then `render` (the technique) and `reference` (the
//! judge) side by side; `tests/layering.rs` checks the arrows.

#![warn(rust_2018_idioms, trivial_casts, unused_qualifications)]

pub mod bench;
pub mod error;
pub mod gpu_scene;
pub mod metrics;
pub mod output;
pub mod probe_dump;
pub mod profile;
pub mod reference;
pub mod render;
pub mod scene;
pub mod view;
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
    Ok(frame.image())
}

/// What `render_file` and `render_sequence` did.
#[derive(Debug, Clone)]
pub struct RenderReport {
    /// The files written (the PNG, or the frames and the GIF).
    pub written: Vec<PathBuf>,
    pub width: u32,
    pub height: u32,
    pub frames: usize,
    pub probes: usize,
    /// Probe faces rendered, over all frames.
    pub faces: usize,
    /// How the bounce rounds of the (last) frame went.
    pub rounds: String,
    pub seconds: f64,
}

/// What to render: a scene file, its overrides, and the validation switch.
#[derive(Debug, Clone)]
pub struct Job {
    pub scene: PathBuf,
    pub overrides: RenderOverrides,
    pub validation: bool,
    /// Seconds: the instant rendered, or the first frame's time of a sequence.
    pub time: f64,
}

/// An animation: `frames` PNGs (or OpenEXRs), frame i at `time + i / fps`.
#[derive(Debug, Clone)]
pub struct Sequence {
    pub frames: u32,
    pub fps: f64,
    /// Where frame_0000.png, ... go (created if missing).
    pub out_dir: Option<PathBuf>,
    /// The numbered frames as OpenEXR (linear 32-bit float, frame_0000.exr,
    /// ...), as `render --out X.exr` writes one, instead of PNG.
    pub exr: bool,
    /// An animated GIF of the same frames.
    pub gif: Option<PathBuf>,
    pub progress: bool,
    /// Frames on the GPU at once (1: one at a time; at most
    /// `render::FRAMES_IN_FLIGHT`).
    pub frames_in_flight: usize,
}

/// Largest number of frames a sequence may ask for.
pub const MAX_FRAMES: u32 = 100_000;
/// Most memory the frames of one GIF may take before encoding.
pub const MAX_GIF_BYTES: u64 = 4 << 30;

/// The output path for a scene when none is given: its stem + `.png`, here.
pub fn default_output(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    PathBuf::from(format!("{stem}.png"))
}

/// Refuses an output path that cannot be written before any work is done.
pub fn check_output_path(flag: &str, out: &Path) -> Result<()> {
    if out.is_dir() {
        return Err(Error::BadInput(format!(
            "{flag} {}: is a folder, expected a file path",
            out.display()
        )));
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(Error::BadInput(format!(
                "{flag} {}: folder {} does not exist",
                out.display(),
                dir.display()
            )));
        }
    }
    Ok(())
}

pub(crate) fn check_time(t: f64) -> Result<()> {
    if !t.is_finite() {
        return Err(Error::BadInput(format!(
            "--time must be a finite number of seconds, got {t}"
        )));
    }
    Ok(())
}

/// Loads the job's scene posed at its time, and a device made with `options`
/// (validation as the job says).
fn load_posed(job: &Job, options: DeviceOptions) -> Result<(Scene, Arc<Device>)> {
    check_time(job.time)?;
    let mut scene = Scene::load(&job.scene, &job.overrides)?;
    scene.set_time(job.time);
    let device = Device::new(&DeviceOptions {
        validation: job.validation,
        ..options
    })?;
    Ok((scene, device))
}

/// The job's posed scene, a device, and a renderer for them.
pub(crate) fn prepare(job: &Job) -> Result<(Scene, Arc<Device>, Renderer)> {
    let (scene, device) = load_posed(job, DeviceOptions::default())?;
    let renderer = Renderer::new(&device, &scene)?;
    Ok((scene, device, renderer))
}

/// One line on what a frame cost and did.
fn log_frame(frame: &render::Frame) {
    let w = &frame.work;
    log::info!(
        "frame: GPU {}, CPU {:.2} ms; probe renders {}/{}, faces {} rendered ({} texels), {} skipped; draws {} issued, {} culled",
        frame.timing.gpu_ms.map_or("not timed".into(), |g| format!("{g:.2} ms")),
        frame.timing.cpu_ms,
        w.probes_rendered,
        w.probes_total,
        w.faces_rendered,
        w.texels_rendered,
        w.faces_skipped,
        w.draws_issued,
        w.draws_culled
    );
    if let Some(f) = frame.lookups.traced_fraction() {
        let [behind, silhouette, steps, mirror, hidden, coarse] = frame.lookups.traced_why;
        log::info!(
            "mirror pixels: {} traced of {} ({:.2}%; hybrid: {behind} behind, {silhouette} at a silhouette, \
             {steps} out of steps, {mirror} met a mirror, {hidden} passed behind a surface, \
             {coarse} where the probe is too coarse)",
            frame.lookups.traced_pixels,
            frame.lookups.mirror_pixels,
            f * 100.0
        );
        if let Some(rays) = frame.lookups.rays {
            log::info!("trace pass: {rays} ray(s) listed by the march pass");
        }
    }
}

/// The `cubeflect render` command: scene file in, PNG (or EXR) out, and with
/// `dump_probes` every probe's faces (a planar probe's one image) as EXR in
/// that folder.
pub fn render_file(job: &Job, out: &Path, dump_probes: Option<&Path>) -> Result<RenderReport> {
    let start = std::time::Instant::now();
    check_output_path("--out", out)?;
    if let Some(dir) = dump_probes.filter(|d| d.exists() && !d.is_dir()) {
        return Err(Error::BadInput(format!(
            "--dump-probes {}: is a file, expected a folder",
            dir.display()
        )));
    }
    let (scene, device, mut renderer) = prepare(job)?;
    renderer.capture_rounds(dump_probes.is_some());
    let frame = renderer.render(&scene)?;
    log_frame(&frame);
    let image = frame.image();
    let probes = renderer.plan().probes.len();
    let dumps = match dump_probes {
        Some(_) => probe_dump::read(&renderer, &scene, &frame)?,
        None => Vec::new(),
    };
    // Everything checked, the device's destruction included, before the
    // output exists: a failed run leaves no file behind.
    drop(renderer);
    Device::close(device)?;
    output::write_image_atomic(&image, &scene.render.display, out)?;
    let mut written = vec![out.to_path_buf()];
    if let Some(dir) = dump_probes {
        written.extend(probe_dump::write(&dumps, dir)?);
    }
    Ok(RenderReport {
        written,
        width: image.width,
        height: image.height,
        frames: 1,
        probes,
        faces: frame.faces_rendered,
        rounds: frame.rounds.reason,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// `cubeflect render --frames N`: one device, renderer, set of pipelines and
/// probes for every frame; the scene is re-posed and re-planned per frame.
/// Refuses sequence options that cannot work, before any work is done.
/// Refuses a frame count or rate that cannot work.
pub(crate) fn check_frames(frames: u32, fps: f64) -> Result<()> {
    if frames == 0 || frames > MAX_FRAMES {
        return Err(Error::BadInput(format!(
            "--frames must be between 1 and {MAX_FRAMES}, got {frames}"
        )));
    }
    if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
        return Err(Error::BadInput(format!(
            "--fps must be above 0 and at most 1000, got {fps}"
        )));
    }
    Ok(())
}

fn check_sequence(job: &Job, seq: &Sequence) -> Result<()> {
    check_frames(seq.frames, seq.fps)?;
    if seq.frames_in_flight == 0 || seq.frames_in_flight > render::FRAMES_IN_FLIGHT {
        return Err(Error::BadInput(format!(
            "--frames-in-flight must be between 1 and {}, got {}",
            render::FRAMES_IN_FLIGHT,
            seq.frames_in_flight
        )));
    }
    if seq.out_dir.is_none() && seq.gif.is_none() {
        return Err(Error::BadInput(
            "--frames needs --out-dir DIR (numbered PNGs) or --gif FILE, or both".into(),
        ));
    }
    if seq.exr && seq.out_dir.is_none() {
        return Err(Error::BadInput(
            "--exr names the numbered frames' format: it goes with --out-dir".into(),
        ));
    }
    if let Some(gif) = &seq.gif {
        check_output_path("--gif", gif)?;
    }
    if let Some(dir) = &seq.out_dir {
        if dir.exists() && !dir.is_dir() {
            return Err(Error::BadInput(format!(
                "--out-dir {}: is a file, expected a folder",
                dir.display()
            )));
        }
    }
    check_time(job.time + (seq.frames - 1) as f64 / seq.fps)
}

pub fn render_sequence(job: &Job, seq: &Sequence) -> Result<RenderReport> {
    let start = std::time::Instant::now();
    check_sequence(job, seq)?;
    let (mut scene, device, mut renderer) = prepare(job)?;
    if seq.gif.is_some() {
        // The GIF's frames are held in memory until it is encoded.
        let (w, h) = (scene.render.width as u64, scene.render.height as u64);
        let bytes = seq.frames as u64 * w * h * 4;
        if bytes > MAX_GIF_BYTES {
            return Err(Error::BadInput(format!(
                "--gif: {} frames of {w}x{h} take {:.1} GiB of memory, more than {} GiB; render fewer or smaller frames, or --out-dir alone",
                seq.frames,
                bytes as f64 / (1u64 << 30) as f64,
                MAX_GIF_BYTES >> 30
            )));
        }
    }
    if let Some(dir) = &seq.out_dir {
        std::fs::create_dir_all(dir).map_err(|source| Error::Io {
            path: dir.clone(),
            source,
        })?;
    }
    let bar = if seq.progress {
        indicatif::ProgressBar::new(seq.frames as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames, {elapsed} elapsed, {eta} left")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut written = Vec::new();
    let mut gif_frames = Vec::new();
    let mut faces = 0;
    let mut last = None;
    let times: Vec<f64> = (0..seq.frames).map(|i| job.time + i as f64 / seq.fps).collect();
    let display = scene.render.display;
    // Each finished frame is encoded and written while the next ones render.
    renderer.render_sequence(&mut scene, &times, seq.frames_in_flight, |i, frame| {
        let written_in = std::time::Instant::now();
        faces += frame.faces_rendered;
        let linear = frame.image();
        // The displayed picture, where a PNG or the GIF shows it: once.
        let shown = (seq.gif.is_some() || (seq.out_dir.is_some() && !seq.exr)).then(|| linear.to_ldr(&display));
        if let Some(dir) = &seq.out_dir {
            let path = dir.join(format!("frame_{i:04}.{}", if seq.exr { "exr" } else { "png" }));
            if seq.exr {
                output::write_exr_atomic(&linear, &path)?;
            } else if let Some(image) = &shown {
                output::write_png_atomic(image, &path)?;
            }
            written.push(path);
        }
        if let (Some(_), Some(image)) = (&seq.gif, shown) {
            gif_frames.push(image);
        }
        last = Some(frame.rounds.reason);
        bar.inc(1);
        log::debug!(
            "frame {i}: read back, encoded and written in {:.1} ms",
            written_in.elapsed().as_secs_f64() * 1e3
        );
        if i + 1 == 20 || i + 1 == seq.frames as usize {
            if let Some(kib) = output::resident_kib() {
                log::debug!("resident memory after {} frame(s): {kib} KiB", i + 1);
            }
        }
        Ok(())
    })?;
    bar.finish_and_clear();
    let probes = renderer.plan().probes.len();
    // Checked before the GIF exists (the numbered frames are written as
    // they finish, so a message at the device's destruction comes after them).
    drop(renderer);
    Device::close(device)?;
    if let Some(gif) = &seq.gif {
        output::write_gif_atomic(&gif_frames, seq.fps, gif)?;
        written.push(gif.clone());
    }
    Ok(RenderReport {
        written,
        width: scene.render.width,
        height: scene.render.height,
        frames: seq.frames as usize,
        probes,
        faces,
        rounds: last.unwrap_or_default(),
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The `cubeflect reference` command: the ray-traced image of the job's scene.
pub fn reference_file(job: &Job, out: &Path, spp: u32, backend: reference::Backend) -> Result<RenderReport> {
    let start = std::time::Instant::now();
    check_output_path("--out", out)?;
    let (scene, device) = load_posed(job, backend.device_options(job.validation))?;
    let r = reference::render_reference_with(&device, &scene, spp, backend)?;
    Device::close(device)?;
    output::write_image_atomic(&r.image, &scene.render.display, out)?;
    Ok(RenderReport {
        written: vec![out.to_path_buf()],
        width: r.image.width,
        height: r.image.height,
        frames: 1,
        probes: 0,
        faces: 0,
        rounds: format!(
            "traced with {spp} sample(s) per pixel, up to {} reflection(s), over {} triangles in {:.2} s ({})",
            scene.render.bounces,
            r.triangles,
            r.seconds,
            backend.describe()
        ),
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The `cubeflect compare` command: metrics of `a` against `b`, optionally over
/// a mask, with an optional heat map of the difference. Two 8-bit files are
/// scored on their sRGB codes; where either is a float file (OpenEXR,
/// Radiance HDR), or `linear` asks, both are scored on linear values.
pub fn compare_files(
    a: &Path,
    b: &Path,
    mask: Option<&Path>,
    diff: Option<&Path>,
    linear: bool,
) -> Result<metrics::Metrics> {
    if let Some(d) = diff {
        check_output_path("--diff", d)?;
    }
    let (la, float_a) = LinearImage::read(a, "image")?;
    let (lb, float_b) = LinearImage::read(b, "image")?;
    let im = mask.map(|m| metrics::read_rgb(m, "mask")).transpose()?;
    let what = |e: String| Error::BadInput(format!("{} vs {}: {e}", a.display(), b.display()));
    let (m, heat) = if linear || float_a || float_b {
        let m = metrics::compare_linear(&la, &lb, im.as_ref()).map_err(what)?;
        (m, diff.map(|_| metrics::heat_map_linear(&la, &lb, 0.25)))
    } else {
        let (ia, ib) = (metrics::read_rgb(a, "image")?, metrics::read_rgb(b, "image")?);
        let m = metrics::compare(&ia, &ib, im.as_ref()).map_err(what)?;
        (m, diff.map(|_| metrics::heat_map(&ia, &ib, 0.25)))
    };
    if let (Some(d), Some(heat)) = (diff, heat) {
        output::write_png_atomic(&heat, d)?;
    }
    Ok(m)
}
