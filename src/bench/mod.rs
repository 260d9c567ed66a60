//! `cubeflect bench`: run time against error, measured so that lookups can
//! be told apart. For each scene and bounce count the ray-traced reference is
//! rendered once at the output size with enough samples (default 64 per
//! pixel) that its noise is below the differences reported; every setting of
//! the sweep (cube size, strategy, lookup, skipping) renders supersampled
//! (default 4x) down to the same size. Errors are taken over the whole image
//! and inside the mirrors (the pixels most of whose reference samples first
//! hit a mirror). Settings are timed round-robin, one frame each in turn,
//! with GPU timestamps (the reference too), so a slow stretch of a noisy
//! machine falls on all of them alike; min / median / max are reported and
//! rows whose ranges overlap are named. The Pareto front (nothing both faster
//! and more accurate) uses the in-mirror error.

use crate::error::{Error, Result};
use crate::metrics::Metrics;
use crate::reference::{render_reference, Reference};
use crate::render::frame::passes::PassKind;
use crate::render::limits::strategy_unsupported;
use crate::render::plan::self_trace::traces_itself;
use crate::render::Renderer;
use crate::scene::{Lookup, RenderOverrides, Scene, Strategy};
use crate::vk::{Device, DeviceOptions};
use serde_json::json;
pub use spread::Spread;
mod score;
pub use staleness::StalenessRow;

mod spread;
pub mod staleness;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Debug, Clone)]
pub struct BenchOptions {
    pub scenes: Vec<PathBuf>,
    pub width: u32,
    pub height: u32,
    /// Supersampling of every setting (the reference samples within the pixel).
    pub ssaa: u32,
    pub spp: u32,
    /// Timed frames per setting, after `warmup` untimed ones.
    pub frames: u32,
    pub warmup: u32,
    pub cube_sizes: Vec<u32>,
    pub strategies: Vec<Strategy>,
    pub lookups: Vec<Lookup>,
    pub bounces: Vec<u32>,
    /// Every mirror's roughness, one sweep each (empty: the scenes' own).
    /// Lookup "trace" is left out where it is above 0 (it traces perfect
    /// mirrors only).
    pub roughness: Vec<f64>,
    /// Also time every setting with every skip off (`--no-skip`).
    pub no_skip: bool,
    /// Also time every setting at full detail (`--no-lod`).
    pub no_lod: bool,
    /// Also time every probe setting with no mirror tracing itself
    /// (`--no-self`), in scenes that have a mirror that does.
    pub no_self: bool,
    /// The staleness sweep instead (`--budgets`): probe budgets in faces a
    /// frame (0: none), each over `staleness_frames` frames at `fps`.
    pub budgets: Vec<u32>,
    pub staleness_frames: u32,
    pub fps: f64,
    /// Score on linear values (`--linear`, `metrics::compare_linear`)
    /// instead of each picture's 8-bit sRGB encoding.
    pub linear: bool,
    pub validation: bool,
}

/// A setting's error against the reference, over the image and inside the
/// mirrors (None: the reference shows no mirror pixel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowError {
    pub image: Metrics,
    pub mirror: Option<Metrics>,
}

impl RowError {
    /// What the Pareto front and the plot use: the in-mirror RMSE where
    /// there are mirror pixels, else the whole image's.
    pub fn ranked(&self) -> f64 {
        self.mirror.unwrap_or(self.image).rmse
    }

    fn to_json(self) -> serde_json::Value {
        let m = |f: fn(&Metrics) -> f64| self.mirror.as_ref().map(f);
        json!({
            "rmse": self.image.rmse, "psnr": self.image.psnr, "flip": self.image.flip,
            "ssim": self.image.ssim,
            "rmse_mirror": m(|x| x.rmse), "psnr_mirror": m(|x| x.psnr), "flip_mirror": m(|x| x.flip),
            "ssim_mirror": m(|x| x.ssim),
            "mirror_pixels": self.mirror.map_or(0, |x| x.pixels),
            "space": self.image.space.name(),
        })
    }
}

#[derive(Debug, Clone)]
pub struct BenchRow {
    pub scene: String,
    pub strategy: Strategy,
    pub lookup: Lookup,
    /// 0 for lookup "trace" (no probes).
    pub cube_size: u32,
    pub bounces: u32,
    pub ssaa: u32,
    /// Rendered with every skip off.
    pub no_skip: bool,
    /// Rendered with every mesh at full detail.
    pub no_lod: bool,
    /// Rendered with no mirror tracing itself (`--no-self`).
    pub no_self: bool,
    pub gpu_ms: Spread,
    /// The triangles the last timed frame drew, every pass's.
    pub triangles: u64,
    pub cpu_ms: Spread,
    /// Probe faces per frame and the GPU time of one, on average.
    pub faces: usize,
    pub face_gpu_ms: Option<f64>,
    /// Of the main pass's mirror pixels, the share that traced its ray.
    pub traced_fraction: Option<f64>,
    /// Lookup "hybrid": the rays its march pass listed for the trace pass
    /// (the last timed frame), and the trace pass's median GPU time.
    pub rays: Option<u32>,
    pub trace_gpu_ms: Option<f64>,
    pub error: RowError,
    pub pareto: bool,
    /// Indices (into the report's rows) of the rows of the same scene and
    /// bounce count whose GPU time ranges overlap this one's.
    pub overlaps: Vec<usize>,
}

#[derive(Debug, Clone)]
pub struct SceneReference {
    pub scene: String,
    /// The roughness every mirror was given (None: the scene's own).
    pub roughness: Option<f64>,
    pub bounces: u32,
    pub spp: u32,
    /// From GPU timestamps around its dispatches (NaN: no timestamps).
    pub gpu_ms: f64,
    /// The pixels most of whose samples first hit a mirror.
    pub mask: image::RgbImage,
}

impl SceneReference {
    /// "room" (bounces 2) -> "room.b2", for the mask's file name.
    pub fn file_key(&self) -> String {
        let path = self.scene.split(" roughness ").next().unwrap_or(&self.scene);
        let stem = std::path::Path::new(path)
            .file_stem()
            .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
        match self.roughness {
            None => format!("{stem}.b{}", self.bounces),
            Some(r) => format!("{stem}.r{r}.b{}", self.bounces),
        }
    }
}

#[derive(Debug, Clone)]
pub struct BenchReport {
    pub device: String,
    pub width: u32,
    pub height: u32,
    pub rows: Vec<BenchRow>,
    pub references: Vec<SceneReference>,
    /// `--budgets`: the staleness sweep's rows (the only ones then).
    pub staleness: Vec<StalenessRow>,
}

/// One setting of the sweep, with the scene as it renders it.
struct Setting {
    scene: Scene,
    renderer: Renderer,
    gpu: Vec<f64>,
    cpu: Vec<f64>,
    per_face: Vec<f64>,
    trace: Vec<f64>,
    last: Option<crate::render::Frame>,
}

/// One setting of the sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Key {
    strategy: Strategy,
    lookup: Lookup,
    /// 0 for lookup "trace".
    size: u32,
    no_skip: bool,
    no_lod: bool,
    no_self: bool,
}

/// The settings of the sweep for one scene.
fn sweep(opts: &BenchOptions) -> Vec<Key> {
    let mut settings = Vec::new();
    let both = |on: bool| if on { vec![false, true] } else { vec![false] };
    for (no_lod, no_self) in both(opts.no_lod)
        .into_iter()
        .flat_map(|l| both(opts.no_self).into_iter().map(move |m| (l, m)))
    {
        for no_skip in both(opts.no_skip) {
            for &lookup in &opts.lookups {
                let key = |strategy, size| Key {
                    strategy,
                    lookup,
                    size,
                    no_skip,
                    no_lod,
                    no_self,
                };
                if lookup == Lookup::Trace {
                    // Trace traces the whole scene, the mirror included:
                    // it has no self trace to turn off.
                    if no_self {
                        continue;
                    }
                    // Trace draws only the main view: LOD changes it little,
                    // but it is timed both ways like the rest.
                    settings.push(key(Strategy::Multiview, 0));
                    continue;
                }
                for &strategy in &opts.strategies {
                    for &size in &opts.cube_sizes {
                        settings.push(key(strategy, size));
                    }
                }
            }
        }
    }
    settings
}

pub fn run(opts: &BenchOptions, progress: impl Fn(&str)) -> Result<BenchReport> {
    if opts.frames == 0 {
        return Err(Error::BadInput("--frames must be at least 1".into()));
    }
    let device = Device::new(&DeviceOptions {
        validation: opts.validation,
        ..Default::default()
    })?;
    if device.info.timestamp_valid_bits == 0 {
        return Err(Error::NoDevice(format!(
            "{} has no timestamps on its queue: nothing to time",
            device.info.name
        )));
    }
    let mut rows = Vec::new();
    let mut references = Vec::new();
    let mut staleness = Vec::new();
    for path in &opts.scenes {
        let overrides = RenderOverrides {
            width: Some(opts.width as i64),
            height: Some(opts.height as i64),
            ssaa: Some(opts.ssaa as i64),
            ..Default::default()
        };
        let loaded = Scene::load(path, &overrides)?;
        if !opts.budgets.is_empty() {
            // The first of each sweep's settings, over time.
            let mut scene = loaded.clone();
            scene.render.lookup = opts.lookups.first().copied().unwrap_or(scene.render.lookup);
            scene.render.strategy = opts.strategies.first().copied().unwrap_or(scene.render.strategy);
            scene.render.cube_size = opts.cube_sizes.first().copied().unwrap_or(scene.render.cube_size);
            scene.render.bounces = opts.bounces.first().copied().unwrap_or(scene.render.bounces);
            let sweep = (
                &opts.budgets[..],
                opts.staleness_frames,
                opts.fps,
                opts.spp,
                opts.linear,
            );
            staleness.extend(staleness::sweep(&device, &scene, sweep, &progress)?);
            continue;
        }
        let roughness: Vec<Option<f64>> = if opts.roughness.is_empty() {
            vec![None]
        } else {
            opts.roughness.iter().copied().map(Some).collect()
        };
        for (rough, &bounces) in roughness.iter().flat_map(|r| opts.bounces.iter().map(move |b| (*r, b))) {
            let mut scene = loaded.clone();
            let mut name = path.display().to_string();
            if let Some(r) = rough {
                for o in scene.objects.iter_mut().filter(|o| o.is_reflector()) {
                    o.material.roughness = r;
                }
                name = format!("{name} roughness {r}");
            }
            // Errors against different references do not compare: the front is
            // per scene and bounce count.
            scene.render.bounces = bounces;
            progress(&format!("{name}: reference, bounces {bounces}, {} spp", opts.spp));
            let reference = render_reference(&device, &scene, opts.spp)?;
            let mut scene_rows = time_settings(&device, &scene, opts, &reference, &progress)?;
            for r in &mut scene_rows {
                r.scene = name.clone();
            }
            mark_pareto(&mut scene_rows);
            let first = rows.len();
            mark_overlaps(&mut scene_rows, first);
            rows.extend(scene_rows);
            references.push(SceneReference {
                scene: name.clone(),
                roughness: rough,
                bounces,
                spp: opts.spp,
                gpu_ms: reference.gpu_ms.unwrap_or(f64::NAN),
                mask: reference.mirror_mask(),
            });
        }
    }
    let device_name = format!("{} ({})", device.info.name, device.info.driver_info);
    Device::close(device)?;
    Ok(BenchReport {
        device: device_name,
        width: opts.width,
        height: opts.height,
        rows,
        references,
        staleness,
    })
}

/// Every setting of the sweep on `scene`: made at once, then frames taken
/// round-robin (one frame of each setting in turn), each frame re-rendering
/// its probes as a frame of a moving scene would (nothing is kept from the
/// frame before, or a still scene would time its main pass alone; culling
/// and face skipping stay on unless the setting turns them off).
fn time_settings(
    device: &Arc<Device>,
    scene: &Scene,
    opts: &BenchOptions,
    reference: &Reference,
    progress: &impl Fn(&str),
) -> Result<Vec<BenchRow>> {
    let mut settings = Vec::new();
    let mut keys = Vec::new();
    // `trace` draws rough mirrors sharp (glsl/include/trace.glsl): no row.
    let rough = scene
        .objects
        .iter()
        .any(|o| o.is_reflector() && o.material.roughness > 0.0);
    let mut told_rough = false;
    for key in sweep(opts) {
        let Key {
            strategy,
            lookup,
            size,
            no_skip,
            no_lod,
            no_self,
        } = key;
        // Trace renders no probe: no strategy to refuse.
        if lookup != Lookup::Trace && strategy_unsupported(&device.info, strategy).is_some() {
            continue;
        }
        if lookup == Lookup::Trace && rough {
            if !told_rough {
                progress(&format!(
                    "{}: trace skipped: it reflects one sharp ray off a rough mirror, where the reference samples the lobe",
                    scene.path.display()
                ));
                told_rough = true;
            }
            continue;
        }
        if lookup == Lookup::Hybrid && !size.is_power_of_two() {
            progress(&format!(
                "{}: hybrid skips cube {size}: its distance pyramids need a power of two",
                scene.path.display()
            ));
            continue;
        }
        let mut s = scene.clone();
        s.render.strategy = strategy;
        s.render.origin.strategy_chosen = true;
        s.render.lookup = lookup;
        s.render.cube_size = size.max(1);
        s.render.cube_auto = false;
        s.render.no_skip = no_skip;
        s.render.no_lod = no_lod;
        // A scene with no mirror that traces itself draws the same either way.
        if no_self && !s.objects.iter().any(|o| traces_itself(&s, o)) {
            continue;
        }
        s.render.no_self = no_self;
        progress(&format!(
            "{}: {} {} cube {size} bounces {}{}{}{}",
            scene.path.display(),
            strategy.name(),
            lookup.name(),
            s.render.bounces,
            if no_skip { " (no skip)" } else { "" },
            if no_lod { " (no lod)" } else { "" },
            if no_self { " (no self)" } else { "" }
        ));
        let renderer = Renderer::new(device, &s)?;
        keys.push(key);
        settings.push(Setting {
            scene: s,
            renderer,
            gpu: Vec::new(),
            cpu: Vec::new(),
            per_face: Vec::new(),
            trace: Vec::new(),
            last: None,
        });
    }
    for i in 0..opts.warmup + opts.frames {
        for s in &mut settings {
            s.renderer.forget_probes();
            s.renderer.submit(&s.scene)?;
            let frame = s.renderer.finish()?;
            if i >= opts.warmup {
                let t = &frame.timing;
                s.gpu.push(t.gpu_ms.unwrap_or(f64::NAN));
                s.cpu.push(t.cpu_ms);
                if frame.faces_rendered > 0 {
                    s.per_face
                        .push(t.round_gpu_ms.iter().sum::<f64>() / frame.faces_rendered as f64);
                }
                let trace = t.passes.iter().filter(|p| p.kind == PassKind::Trace);
                s.trace.extend(trace.map(|p| p.gpu_ms));
            }
            s.last = Some(frame);
        }
    }
    let mask = reference.mirror_mask();
    let mut rows = Vec::new();
    for (s, key) in settings.into_iter().zip(keys) {
        let frame = s.last.expect("at least one frame per setting");
        let triangles = crate::render::gpu::timing::triangles_drawn(&frame.timing.passes);
        let image = frame.image();
        let (whole, mirror) = score::score(&image, &reference.image, &mask, opts.linear, &s.scene.render.display)?;
        rows.push(BenchRow {
            scene: String::new(),
            strategy: key.strategy,
            lookup: key.lookup,
            cube_size: key.size,
            bounces: s.scene.render.bounces,
            ssaa: s.scene.render.ssaa,
            no_skip: key.no_skip,
            no_lod: key.no_lod,
            no_self: key.no_self,
            gpu_ms: Spread::of(s.gpu),
            triangles,
            cpu_ms: Spread::of(s.cpu),
            faces: frame.faces_rendered,
            face_gpu_ms: (!s.per_face.is_empty()).then(|| Spread::of(s.per_face).median),
            traced_fraction: frame.lookups.traced_fraction(),
            rays: frame.lookups.rays,
            trace_gpu_ms: (!s.trace.is_empty()).then(|| Spread::of(s.trace).median),
            error: RowError { image: whole, mirror },
            pareto: false,
            overlaps: Vec::new(),
        });
    }
    Ok(rows)
}

/// Marks the rows no other row beats on both median GPU time and in-mirror
/// error; a row without a finite time or error is never on the front.
pub fn mark_pareto(rows: &mut [BenchRow]) {
    let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.gpu_ms.median, r.error.ranked())).collect();
    for (i, r) in rows.iter_mut().enumerate() {
        let (t, e) = points[i];
        r.pareto = t.is_finite()
            && e.is_finite()
            && !points
                .iter()
                .enumerate()
                .any(|(j, &(t2, e2))| j != i && t2 <= t && e2 <= e && (t2 < t || e2 < e));
    }
}

/// Names, per row, the other rows (numbered from `first`) whose GPU time
/// ranges overlap its own: their order in time is not measured.
pub fn mark_overlaps(rows: &mut [BenchRow], first: usize) {
    let spreads: Vec<Spread> = rows.iter().map(|r| r.gpu_ms).collect();
    for (i, r) in rows.iter_mut().enumerate() {
        r.overlaps = (0..spreads.len())
            .filter(|&j| j != i && spreads[i].overlaps(&spreads[j]))
            .map(|j| first + j)
            .collect();
    }
}

impl BenchRow {
    fn label(&self) -> String {
        let lod = format!(
            "{}{}",
            if self.no_lod { " no-lod" } else { "" },
            if self.no_self { " no-self" } else { "" }
        );
        if self.lookup == Lookup::Trace {
            format!("trace{lod}")
        } else {
            format!(
                "{} {} {}{}{lod}",
                self.lookup.name(),
                self.strategy.name(),
                self.cube_size,
                if self.no_skip { " no-skip" } else { "" }
            )
        }
    }
}

impl BenchReport {
    pub fn table(&self) -> String {
        let mut s = format!("device: {}\nimage: {}x{}\n", self.device, self.width, self.height);
        if !self.staleness.is_empty() {
            s.push_str(&staleness::table(&self.staleness));
            return s;
        }
        for r in &self.references {
            let _ = writeln!(
                s,
                "reference {} (bounces {}): {} spp, GPU {:.3} ms",
                r.scene, r.bounces, r.spp, r.gpu_ms
            );
        }
        let _ = writeln!(
            s,
            "{:>3} {:<24} {:>9} {:>9} {:>5} {:>2} {:>4} {:>4} {:>4} {:>4} {:>10} {:>26} {:>6} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>15}  pareto  overlaps",
            "#",
            "scene",
            "strategy",
            "lookup",
            "cube",
            "b",
            "ssaa",
            "skip",
            "lod",
            "self",
            "triangles",
            "gpu ms min / median / max",
            "faces",
            "ms/face",
            "psnr",
            "flip",
            "psnr_m",
            "flip_m",
            "traced",
            "rays (trace ms)",
        );
        for (i, r) in self.rows.iter().enumerate() {
            let mirror =
                |f: fn(&Metrics) -> f64| r.error.mirror.as_ref().map_or("-".into(), |m| format!("{:.3}", f(m)));
            let _ = writeln!(
                s,
                "{:>3} {:<24} {:>9} {:>9} {:>5} {:>2} {:>4} {:>4} {:>4} {:>4} {:>10} {:>26} {:>6} {:>8} {:>7.2} {:>7.4} {:>7} {:>7} {:>7} {:>15}  {:<6}  {}",
                i,
                r.scene,
                if r.lookup == Lookup::Trace { "-" } else { r.strategy.name() },
                r.lookup.name(),
                if r.cube_size == 0 { "-".to_string() } else { r.cube_size.to_string() },
                r.bounces,
                r.ssaa,
                if r.no_skip { "off" } else { "on" },
                if r.no_lod { "off" } else { "on" },
                if r.no_self { "off" } else { "auto" },
                r.triangles,
                format!("{:.2} / {:.2} / {:.2}", r.gpu_ms.min, r.gpu_ms.median, r.gpu_ms.max),
                r.faces,
                r.face_gpu_ms.map_or("-".to_string(), |f| format!("{f:.4}")),
                r.error.image.psnr,
                r.error.image.flip,
                mirror(|m| m.psnr),
                mirror(|m| m.flip),
                r.traced_fraction.map_or("-".into(), |f| format!("{:.2}%", f * 100.0)),
                r.rays.map_or("-".into(), |n| format!(
                    "{n} ({})",
                    r.trace_gpu_ms.map_or("-".into(), |t| format!("{t:.2}"))
                )),
                if r.pareto { "*" } else { "" },
                r.overlaps.iter().map(|j| j.to_string()).collect::<Vec<_>>().join(",")
            );
        }
        s.push_str(
            "psnr_m, flip_m: inside the mirrors. traced: the share of mirror pixels that traced their ray. rays: those hybrid's march pass listed for its trace pass, and the trace pass's median GPU ms. overlaps: rows whose GPU time ranges overlap this one's (their order is not measured).\n",
        );
        s
    }

    /// The report; each reference's mask is named `{mask_prefix}{scene}.b{bounces}.png`
    /// (`{scene}.r{roughness}.b{bounces}` with `--roughness`).
    pub fn to_json(&self, mask_prefix: &str) -> serde_json::Value {
        json!({
            "device": self.device,
            "width": self.width,
            "height": self.height,
            "staleness": staleness::to_json(&self.staleness),
            "references": self.references.iter().map(|r| json!({
                "scene": r.scene, "roughness": r.roughness, "bounces": r.bounces, "spp": r.spp, "gpu_ms": r.gpu_ms,
                "mask": format!("{mask_prefix}{}.png", r.file_key()),
            })).collect::<Vec<_>>(),
            "rows": self.rows.iter().map(|r| json!({
                "scene": r.scene,
                "strategy": r.strategy.name(),
                "lookup": r.lookup.name(),
                "cube_size": r.cube_size,
                "bounces": r.bounces,
                "ssaa": r.ssaa,
                "no_skip": r.no_skip,
                "no_lod": r.no_lod,
                "no_self": r.no_self,
                "triangles": r.triangles,
                "gpu_ms": r.gpu_ms.to_json(),
                "cpu_ms": r.cpu_ms.to_json(),
                "faces": r.faces,
                "face_gpu_ms": r.face_gpu_ms,
                "traced_fraction": r.traced_fraction,
                "rays": r.rays,
                "trace_gpu_ms": r.trace_gpu_ms,
                "error": r.error.to_json(),
                "pareto": r.pareto,
                "overlaps": r.overlaps,
            })).collect::<Vec<_>>(),
        })
    }

    /// The panels: one per scene and bounce count, in row order.
    fn panels(&self) -> Vec<(String, u32)> {
        let mut v: Vec<(String, u32)> = self.rows.iter().map(|r| (r.scene.clone(), r.bounces)).collect();
        v.dedup();
        v
    }

    /// In-mirror error (RMSE, the whole image's where there are no mirror
    /// pixels) against GPU time on a log axis, a panel per scene and bounce
    /// count: a colour per lookup, the min-max time range as error bars, the
    /// Pareto front joined, the reference's time as a dashed line.
    pub fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        use plotters::prelude::*;
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let panels = self.panels();
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (area, (scene, bounces)) in areas.iter().zip(&panels) {
            self.draw_panel(area, scene, *bounces)?;
        }
        root.present().map_err(e)
    }

    /// Panel (`scene`, `bounces`)'s rows, the reference's GPU time, and its
    /// axes: the shortest and longest time and the largest error.
    fn panel_data(&self, scene: &str, bounces: u32) -> (Vec<&BenchRow>, Option<f64>, (f64, f64, f64)) {
        let rows: Vec<&BenchRow> = self
            .rows
            .iter()
            .filter(|r| r.scene == scene && r.bounces == bounces)
            .collect();
        let reference = self
            .references
            .iter()
            .find(|r| r.scene == scene && r.bounces == bounces)
            .map(|r| r.gpu_ms)
            .filter(|t| t.is_finite() && *t > 0.0);
        let times: Vec<f64> = rows
            .iter()
            .flat_map(|r| [r.gpu_ms.min, r.gpu_ms.max])
            .chain(reference)
            .filter(|t| t.is_finite() && *t > 0.0)
            .collect();
        let tmin = times.iter().copied().fold(f64::MAX, f64::min).min(1e9);
        let tmax = times.iter().copied().fold(0.0, f64::max).max(tmin * 1.01);
        let emax = rows
            .iter()
            .map(|r| r.error.ranked())
            .filter(|x| x.is_finite())
            .fold(0.0, f64::max);
        (rows, reference, (tmin, tmax, emax))
    }

    /// One panel: scene `scene` at `bounces`, error against GPU time.
    fn draw_panel<DB: plotters::prelude::DrawingBackend>(
        &self,
        area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
        scene: &str,
        bounces: u32,
    ) -> std::result::Result<(), String> {
        use plotters::prelude::*;
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let colour = |l: Lookup| match l {
            Lookup::Infinite => RGBColor(214, 39, 40),
            Lookup::Box => RGBColor(31, 119, 180),
            Lookup::Distance => RGBColor(44, 160, 44),
            Lookup::Trace => RGBColor(148, 103, 189),
            Lookup::Hybrid => RGBColor(255, 127, 14),
        };
        let (rows, reference, (tmin, tmax, emax)) = self.panel_data(scene, bounces);
        let mirror = rows.iter().any(|r| r.error.mirror.is_some());
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "{scene}, bounces {bounces}: error against run time ({}x{})",
                    self.width, self.height
                ),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d((tmin / 1.25..tmax * 1.25).log_scale(), 0.0..emax * 1.15 + 1e-6)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("GPU time per frame, ms (log scale; bars: min to max)")
            .y_desc(if mirror {
                "RMSE inside the mirrors"
            } else {
                "RMSE over the image"
            })
            .draw()
            .map_err(e)?;
        if let Some(t) = reference {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(t, 0.0), (t, emax * 1.15 + 1e-6)],
                    6,
                    4,
                    BLACK.mix(0.6).stroke_width(1),
                ))
                .map_err(e)?
                .label(format!("reference ({t:.0} ms)"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK.mix(0.6)));
        }
        let mut front: Vec<&&BenchRow> = rows.iter().filter(|r| r.pareto).collect();
        front.sort_by(|a, b| a.gpu_ms.median.total_cmp(&b.gpu_ms.median));
        chart
            .draw_series(LineSeries::new(
                front.iter().map(|r| (r.gpu_ms.median, r.error.ranked())),
                BLACK.stroke_width(2),
            ))
            .map_err(e)?
            .label("Pareto front")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK.stroke_width(2)));
        for lookup in Lookup::ALL {
            let ours: Vec<&&BenchRow> = rows.iter().filter(|r| r.lookup == lookup).collect();
            if ours.is_empty() {
                continue;
            }
            let c = colour(lookup);
            chart
                .draw_series(ours.iter().map(|r| {
                    let y = r.error.ranked();
                    PathElement::new(vec![(r.gpu_ms.min, y), (r.gpu_ms.max, y)], c.stroke_width(1))
                }))
                .map_err(e)?;
            chart
                .draw_series(
                    ours.iter()
                        .map(|r| Circle::new((r.gpu_ms.median, r.error.ranked()), 4, c.filled())),
                )
                .map_err(e)?
                .label(lookup.name())
                .legend(move |(x, y)| Circle::new((x + 8, y), 4, c.filled()));
            chart
                .draw_series(ours.iter().filter(|r| r.pareto).map(|r| {
                    EmptyElement::at((r.gpu_ms.median, r.error.ranked()))
                        + Text::new(r.label(), (6, -16), ("sans-serif", 11).into_font())
                }))
                .map_err(e)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()
            .map_err(e)?;
        Ok(())
    }

    /// The plot as SVG (plotters lays text out with a TrueType font's
    /// metrics, so this needs the font `png` does).
    pub fn svg(&self) -> std::result::Result<String, String> {
        register_font()?;
        let mut svg = String::new();
        {
            let h = 420 * self.panels().len().max(1) as u32;
            let root = plotters::prelude::IntoDrawingArea::into_drawing_area(
                plotters::prelude::SVGBackend::with_string(&mut svg, (900, h)),
            );
            self.draw(root)?;
        }
        Ok(svg)
    }

    /// The plot as a PNG image; text needs a TrueType font on the system
    /// (DejaVu Sans, Debian's fonts-dejavu-core).
    pub fn png(&self) -> std::result::Result<image::RgbImage, String> {
        register_font()?;
        let (w, h) = (900u32, 420 * self.panels().len().max(1) as u32);
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = plotters::prelude::IntoDrawingArea::into_drawing_area(
                plotters::prelude::BitMapBackend::with_buffer(&mut buf, (w, h)),
            );
            self.draw(root)?;
        }
        image::RgbImage::from_raw(w, h, buf).ok_or_else(|| "the plot's buffer has the wrong size".into())
    }
}

/// Fonts plotters' bitmap backend may draw text with, most common first.
const FONTS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

fn register_font() -> std::result::Result<(), String> {
    static REGISTERED: std::sync::OnceLock<std::result::Result<(), String>> = std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let bytes = FONTS.iter().find_map(|p| std::fs::read(p).ok()).ok_or_else(|| {
                format!(
                    "a PNG plot needs a TrueType font for its text, and none of {} exists (install fonts-dejavu-core, or write the plot as .svg)",
                    FONTS.join(", ")
                )
            })?;
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, bytes)
                .map_err(|_| "the font for the plot's text is not a TrueType font".to_string())
        })
        .clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metrics(rmse: f64) -> Metrics {
        Metrics {
            rmse,
            psnr: -20.0 * rmse.log10(),
            ssim: 0.9,
            flip: 0.1,
            pixels: 10,
            space: crate::metrics::Space::Srgb8,
        }
    }

    fn row(gpu: f64, rmse: f64) -> BenchRow {
        BenchRow {
            scene: "s".into(),
            strategy: Strategy::Multiview,
            lookup: Lookup::Infinite,
            cube_size: 64,
            bounces: 1,
            ssaa: 4,
            no_skip: false,
            no_lod: false,
            no_self: false,
            triangles: 0,
            gpu_ms: Spread {
                min: gpu * 0.9,
                median: gpu,
                max: gpu * 1.1,
            },
            cpu_ms: Spread::of(vec![0.1]),
            faces: 6,
            face_gpu_ms: Some(gpu / 6.0),
            traced_fraction: None,
            rays: None,
            trace_gpu_ms: None,
            error: RowError {
                image: metrics(0.5),
                mirror: Some(metrics(rmse)),
            },
            pareto: false,
            overlaps: Vec::new(),
        }
    }

    #[test]
    fn pareto_keeps_only_settings_nothing_beats_on_both_with_the_in_mirror_error() {
        let mut rows = vec![
            row(1.0, 0.5),
            row(2.0, 0.2),
            row(3.0, 0.3),
            row(4.0, 0.1),
            row(2.0, 0.2),
        ];
        // The whole image's error would rank row 2 best: the front ignores it.
        rows[2].error.image = metrics(0.01);
        mark_pareto(&mut rows);
        assert_eq!(
            rows.iter().map(|r| r.pareto).collect::<Vec<_>>(),
            vec![true, true, false, true, true]
        );
        // Without mirror pixels the whole image's error ranks.
        rows[2].error.mirror = None;
        mark_pareto(&mut rows);
        assert!(rows[2].pareto);
        // A row never timed is never on the front (NaN compares false).
        rows[2].gpu_ms = Spread::of(Vec::new());
        mark_pareto(&mut rows);
        assert!(!rows[2].pareto);
    }

    #[test]
    fn spreads_and_their_overlaps() {
        let s = Spread::of(vec![3.0, 1.0, 2.0, 10.0, 2.5]);
        assert_eq!((s.min, s.median, s.max), (1.0, 2.5, 10.0));
        assert!(Spread::of(Vec::new()).median.is_nan());
        let mut rows = vec![row(1.0, 0.5), row(1.05, 0.2), row(5.0, 0.1)];
        mark_overlaps(&mut rows, 10);
        assert_eq!(rows[0].overlaps, vec![11]);
        assert_eq!(rows[1].overlaps, vec![10]);
        assert!(rows[2].overlaps.is_empty());
    }

    #[test]
    fn json_has_the_documented_shape_and_the_plot_a_panel_per_bounce_count() {
        let mut rows = vec![row(1.0, 0.3), row(2.0, 0.2)];
        rows[1].bounces = 2;
        rows[1].error.mirror = None;
        mark_pareto(&mut rows);
        let report = BenchReport {
            device: "dev \"x\"".into(),
            width: 8,
            height: 6,
            rows,
            references: vec![SceneReference {
                scene: "s".into(),
                roughness: None,
                bounces: 1,
                spp: 64,
                gpu_ms: 500.0,
                mask: image::RgbImage::new(8, 6),
            }],
            staleness: Vec::new(),
        };
        let j = report.to_json("");
        // Through a string and back: what a reader of the file gets.
        let j: serde_json::Value = serde_json::from_str(&j.to_string()).unwrap();
        assert_eq!(j["device"], "dev \"x\"");
        let r = &j["rows"][0];
        for key in ["scene", "strategy", "lookup", "cube_size", "bounces", "ssaa", "pareto"] {
            assert!(!r[key].is_null(), "{key} missing: {r}");
        }
        assert_eq!(r["gpu_ms"]["median"], 1.0);
        assert_eq!(r["gpu_ms"]["min"], 0.9);
        assert_eq!(r["error"]["rmse"], 0.5, "the whole image's");
        assert_eq!(r["error"]["rmse_mirror"], 0.3, "inside the mirrors");
        for key in ["rmse", "psnr", "flip", "psnr_mirror", "flip_mirror"] {
            assert!(r["error"][key].is_number(), "{key}: {r}");
        }
        assert!(j["rows"][1]["error"]["rmse_mirror"].is_null(), "no mirror pixels: null");
        assert_eq!(j["references"][0]["spp"], 64);
        assert_eq!(j["references"][0]["gpu_ms"], 500.0);
        assert_eq!(j["references"][0]["mask"], "s.b1.png");
        let table = report.table();
        let numbered = |l: &&str| l.split_whitespace().next().is_some_and(|w| w.parse::<usize>().is_ok());
        assert_eq!(table.lines().filter(numbered).count(), 2, "a line per row: {table}");
        let svg = report.svg().unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(
            svg.contains("s, bounces 1:") && svg.contains("s, bounces 2:"),
            "a panel per bounce count"
        );
        assert!(svg.contains("GPU time per frame, ms"), "the time axis has its unit");
        assert!(svg.contains("reference (500 ms)"), "the reference is in the legend");
        assert!(svg.contains("RMSE inside the mirrors"));
    }
}
