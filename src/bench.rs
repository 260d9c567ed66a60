//! `cubeflect bench`: run time against error. For each scene the ray-traced
//! reference is rendered once; then every setting of the sweep (cube size,
//! strategy, lookup, bounces) renders warm-up and timed frames, and its median
//! GPU time (timestamps), median CPU time and error against the reference are
//! recorded. Non-dominated settings (nothing both faster and more accurate) are
//! marked, and the trade is drawn as an SVG.

use crate::error::{Error, Result};
use crate::metrics::{compare, Metrics};
use crate::reference::render_reference;
use crate::render::limits::strategy_unsupported;
use crate::render::{Frame, Renderer, FRAMES_IN_FLIGHT};
use crate::scene::{Lookup, RenderOverrides, Scene, Strategy};
use crate::vk::{Device, DeviceOptions};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Debug, Clone)]
pub struct BenchOptions {
    pub scenes: Vec<PathBuf>,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    /// Timed frames per setting, after one warm-up frame.
    pub frames: u32,
    pub cube_sizes: Vec<u32>,
    pub strategies: Vec<Strategy>,
    pub lookups: Vec<Lookup>,
    pub bounces: Vec<u32>,
    /// Also time every setting with every skip off (`--no-skip`).
    pub no_skip: bool,
    pub validation: bool,
}

#[derive(Debug, Clone)]
pub struct BenchRow {
    pub scene: String,
    pub strategy: Strategy,
    pub lookup: Lookup,
    /// 0 for lookup "trace" (no probes).
    pub cube_size: u32,
    pub bounces: u32,
    /// Rendered with every skip off.
    pub no_skip: bool,
    pub gpu_ms: f64,
    pub cpu_ms: f64,
    /// Probe faces per frame and the GPU time of one, on average.
    pub faces: usize,
    pub face_gpu_ms: Option<f64>,
    pub error: Metrics,
    pub pareto: bool,
}

#[derive(Debug, Clone)]
pub struct SceneReference {
    pub scene: String,
    pub spp: u32,
    pub seconds: f64,
}

#[derive(Debug, Clone)]
pub struct BenchReport {
    pub device: String,
    pub width: u32,
    pub height: u32,
    pub rows: Vec<BenchRow>,
    pub references: Vec<SceneReference>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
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
    for path in &opts.scenes {
        let overrides = RenderOverrides {
            width: Some(opts.width as i64),
            height: Some(opts.height as i64),
            ssaa: Some(1),
            ..Default::default()
        };
        let mut scene = Scene::load(path, &overrides)?;
        let name = path.display().to_string();
        for &bounces in &opts.bounces {
            // Errors against different references do not compare: the front is
            // per scene and bounce count.
            let mut scene_rows = Vec::new();
            scene.render.bounces = bounces;
            progress(&format!("{name}: reference, bounces {bounces}, {} spp", opts.spp));
            let reference = render_reference(&device, &scene, opts.spp)?;
            let reference_png = reference.image.to_srgb8();
            references.push(SceneReference {
                scene: format!("{name} (bounces {bounces})"),
                spp: opts.spp,
                seconds: reference.seconds,
            });
            let mut settings = Vec::new();
            let skips: &[bool] = if opts.no_skip { &[false, true] } else { &[false] };
            for &no_skip in skips {
                for &lookup in &opts.lookups {
                    if lookup == Lookup::Trace {
                        settings.push((Strategy::Multiview, lookup, 0, no_skip));
                        continue;
                    }
                    for &strategy in &opts.strategies {
                        for &size in &opts.cube_sizes {
                            settings.push((strategy, lookup, size, no_skip));
                        }
                    }
                }
            }
            for (strategy, lookup, size, no_skip) in settings {
                if strategy_unsupported(&device.info, strategy).is_some() {
                    continue;
                }
                scene.render.strategy = strategy;
                scene.render.origin.strategy_chosen = true;
                scene.render.lookup = lookup;
                scene.render.cube_size = size.max(1);
                scene.render.no_skip = no_skip;
                progress(&format!(
                    "{name}: {} {} cube {size} bounces {bounces}{}",
                    strategy.name(),
                    lookup.name(),
                    if no_skip { " (no skip)" } else { "" }
                ));
                let (frame, timing) = time_setting(&device, &mut scene, opts.frames)?;
                let image = frame.image().to_srgb8();
                let error = compare(&image, &reference_png, None).map_err(Error::BadInput)?;
                scene_rows.push(BenchRow {
                    scene: name.clone(),
                    strategy,
                    lookup,
                    cube_size: size,
                    bounces,
                    no_skip,
                    gpu_ms: timing.gpu_ms,
                    cpu_ms: timing.cpu_ms,
                    faces: frame.faces_rendered,
                    face_gpu_ms: timing.face_gpu_ms,
                    error,
                    pareto: false,
                });
            }
            mark_pareto(&mut scene_rows);
            rows.extend(scene_rows);
        }
    }
    device.check_validation()?;
    Ok(BenchReport {
        device: format!("{} ({})", device.info.name, device.info.driver_info),
        width: opts.width,
        height: opts.height,
        rows,
        references,
    })
}

/// Medians over the timed frames of one setting.
struct SettingTiming {
    gpu_ms: f64,
    cpu_ms: f64,
    face_gpu_ms: Option<f64>,
}

/// One warm-up frame, then `frames` timed ones, two in flight; returns the
/// last frame and the medians. Every frame renders its probes as a frame of
/// a moving scene would (nothing is kept from the frame before): a still
/// scene would otherwise time its main pass alone. Culling and face skipping
/// stay on unless the scene says `no_skip`.
fn time_setting(device: &Arc<Device>, scene: &mut Scene, frames: u32) -> Result<(Frame, SettingTiming)> {
    let mut renderer = Renderer::new(device, scene)?;
    let (mut gpu, mut cpu, mut per_face) = (Vec::new(), Vec::new(), Vec::new());
    let mut last = None;
    renderer.run_frames(
        frames as usize + 1,
        FRAMES_IN_FLIGHT,
        |r, _| {
            r.forget_probes();
            r.submit(scene)
        },
        |i, frame, _| {
            // Frame 0 is the warm-up.
            if i > 0 {
                let t = &frame.timing;
                gpu.push(t.gpu_ms.unwrap_or(f64::NAN));
                cpu.push(t.cpu_ms);
                if frame.faces_rendered > 0 {
                    per_face.push(t.round_gpu_ms.iter().sum::<f64>() / frame.faces_rendered as f64);
                }
            }
            last = Some(frame);
            Ok(())
        },
    )?;
    let frame = last.expect("at least one frame rendered");
    Ok((
        frame,
        SettingTiming {
            gpu_ms: median(gpu),
            cpu_ms: median(cpu),
            face_gpu_ms: (!per_face.is_empty()).then(|| median(per_face)),
        },
    ))
}

/// Marks the rows no other row beats on both GPU time and RMSE.
pub fn mark_pareto(rows: &mut [BenchRow]) {
    let points: Vec<(f64, f64)> = rows.iter().map(|r| (r.gpu_ms, r.error.rmse)).collect();
    for (i, r) in rows.iter_mut().enumerate() {
        let (t, e) = points[i];
        r.pareto = !points
            .iter()
            .enumerate()
            .any(|(j, &(t2, e2))| j != i && t2 <= t && e2 <= e && (t2 < t || e2 < e));
    }
}

impl BenchReport {
    pub fn table(&self) -> String {
        let mut s = format!("device: {}\nimage: {}x{}\n", self.device, self.width, self.height);
        for r in &self.references {
            let _ = writeln!(s, "reference {}: {} spp in {:.3} s", r.scene, r.spp, r.seconds);
        }
        let _ = writeln!(
            s,
            "{:<28} {:>9} {:>9} {:>5} {:>3} {:>4} {:>10} {:>9} {:>6} {:>10} {:>8} {:>7} {:>7} {:>7}  pareto",
            "scene",
            "strategy",
            "lookup",
            "cube",
            "b",
            "skip",
            "gpu ms",
            "cpu ms",
            "faces",
            "ms/face",
            "rmse",
            "psnr",
            "ssim",
            "flip"
        );
        for r in &self.rows {
            let _ = writeln!(
                s,
                "{:<28} {:>9} {:>9} {:>5} {:>3} {:>4} {:>10.3} {:>9.3} {:>6} {:>10} {:>8.5} {:>7.2} {:>7.4} {:>7.4}  {}",
                r.scene,
                if r.lookup == Lookup::Trace {
                    "-"
                } else {
                    r.strategy.name()
                },
                r.lookup.name(),
                if r.cube_size == 0 {
                    "-".to_string()
                } else {
                    r.cube_size.to_string()
                },
                r.bounces,
                if r.no_skip { "off" } else { "on" },
                r.gpu_ms,
                r.cpu_ms,
                r.faces,
                r.face_gpu_ms.map_or("-".to_string(), |f| format!("{f:.4}")),
                r.error.rmse,
                r.error.psnr,
                r.error.ssim,
                r.error.flip,
                if r.pareto { "*" } else { "" }
            );
        }
        s
    }

    pub fn to_json(&self) -> String {
        let esc = |s: &str| s.replace('\\', "\\\\").replace('"', "\\\"");
        let num = |x: f64| {
            if x.is_finite() {
                format!("{x:.6}")
            } else {
                "null".into()
            }
        };
        let mut s = format!(
            "{{\n  \"device\": \"{}\",\n  \"width\": {},\n  \"height\": {},\n  \"references\": [\n",
            esc(&self.device),
            self.width,
            self.height
        );
        for (i, r) in self.references.iter().enumerate() {
            let _ = writeln!(
                s,
                "    {{\"scene\": \"{}\", \"spp\": {}, \"seconds\": {}}}{}",
                esc(&r.scene),
                r.spp,
                num(r.seconds),
                if i + 1 < self.references.len() { "," } else { "" }
            );
        }
        s.push_str("  ],\n  \"rows\": [\n");
        for (i, r) in self.rows.iter().enumerate() {
            let _ = writeln!(
                s,
                "    {{\"scene\": \"{}\", \"strategy\": \"{}\", \"lookup\": \"{}\", \"cube_size\": {}, \"bounces\": {}, \"no_skip\": {}, \"gpu_ms\": {}, \"cpu_ms\": {}, \"faces\": {}, \"face_gpu_ms\": {}, \"error\": {}, \"pareto\": {}}}{}",
                esc(&r.scene),
                r.strategy.name(),
                r.lookup.name(),
                r.cube_size,
                r.bounces,
                r.no_skip,
                num(r.gpu_ms),
                num(r.cpu_ms),
                r.faces,
                r.face_gpu_ms.map_or("null".into(), num),
                r.error.to_json(),
                r.pareto,
                if i + 1 < self.rows.len() { "," } else { "" }
            );
        }
        s.push_str("  ]\n}\n");
        s
    }

    /// Run time (log scale) against RMSE, a panel per scene; the Pareto front
    /// is joined and labelled, the reference's time drawn as a dashed line.
    pub fn svg(&self) -> String {
        // A panel per scene and bounce count (each has its own reference).
        let scenes: Vec<(String, u32)> = {
            let mut v: Vec<(String, u32)> = self.rows.iter().map(|r| (r.scene.clone(), r.bounces)).collect();
            v.dedup();
            v
        };
        let (pw, ph, ml, mt) = (760.0, 380.0, 70.0, 40.0);
        let height = scenes.len().max(1) as f64 * (ph + 80.0) + 20.0;
        let mut s = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{height}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
            pw + ml + 180.0
        );
        let colour = |l: Lookup| match l {
            Lookup::Infinite => "#d62728",
            Lookup::Box => "#1f77b4",
            Lookup::Distance => "#2ca02c",
            Lookup::Trace => "#9467bd",
        };
        for (k, (scene, bounces)) in scenes.iter().enumerate() {
            let rows: Vec<&BenchRow> = self
                .rows
                .iter()
                .filter(|r| &r.scene == scene && r.bounces == *bounces)
                .collect();
            let key = format!("{scene} (bounces {bounces})");
            let refs: Vec<f64> = self
                .references
                .iter()
                .filter(|r| r.scene == key)
                .map(|r| r.seconds * 1e3)
                .collect();
            let top = mt + k as f64 * (ph + 80.0);
            let times: Vec<f64> = rows
                .iter()
                .map(|r| r.gpu_ms)
                .chain(refs.iter().copied())
                .filter(|t| *t > 0.0)
                .collect();
            let (tmin, tmax) = times
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), &t| (a.min(t), b.max(t)));
            let (lx0, lx1) = ((tmin * 0.8).log10(), (tmax * 1.25).log10());
            let emax = rows.iter().map(|r| r.error.rmse).fold(0.0, f64::max) * 1.1 + 1e-9;
            let x = |t: f64| ml + (t.max(1e-9).log10() - lx0) / (lx1 - lx0).max(1e-9) * pw;
            let y = |e: f64| top + ph - e / emax * ph;
            let _ = writeln!(
                s,
                "<text x=\"{ml}\" y=\"{}\" font-size=\"14\">{}, bounces {} — run time against error ({}x{})</text>",
                top - 12.0,
                scene,
                bounces,
                self.width,
                self.height
            );
            let _ = writeln!(
                s,
                "<rect x=\"{ml}\" y=\"{top}\" width=\"{pw}\" height=\"{ph}\" fill=\"none\" stroke=\"#888\"/>"
            );
            let mut decade = lx0.floor() as i32;
            while (decade as f64) <= lx1 {
                for m in [1.0, 2.0, 5.0] {
                    let t = m * 10f64.powi(decade);
                    if t.log10() >= lx0 && t.log10() <= lx1 {
                        let _ = writeln!(s, "<line x1=\"{0}\" y1=\"{top}\" x2=\"{0}\" y2=\"{1}\" stroke=\"#eee\"/><text x=\"{0}\" y=\"{2}\" text-anchor=\"middle\">{t}</text>", x(t), top + ph, top + ph + 15.0);
                    }
                }
                decade += 1;
            }
            for i in 0..=4 {
                let e = emax * i as f64 / 4.0;
                let _ = writeln!(
                    s,
                    "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{e:.3}</text>",
                    ml - 6.0,
                    y(e) + 4.0
                );
            }
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">GPU time per frame, ms (log)</text>",
                ml + pw / 2.0,
                top + ph + 32.0
            );
            let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" transform=\"rotate(-90 {} {})\" text-anchor=\"middle\">RMSE vs reference</text>", ml - 48.0, top + ph / 2.0, ml - 48.0, top + ph / 2.0);
            for t in &refs {
                let _ = writeln!(s, "<line x1=\"{0}\" y1=\"{top}\" x2=\"{0}\" y2=\"{1}\" stroke=\"#555\" stroke-dasharray=\"4 3\"/><text x=\"{2}\" y=\"{3}\" text-anchor=\"end\">reference {t:.0} ms</text>", x(*t), top + ph, x(*t) - 4.0, top + 14.0);
            }
            let mut front: Vec<&&BenchRow> = rows.iter().filter(|r| r.pareto).collect();
            front.sort_by(|a, b| a.gpu_ms.total_cmp(&b.gpu_ms));
            let path: Vec<String> = front
                .iter()
                .map(|r| format!("{:.1},{:.1}", x(r.gpu_ms), y(r.error.rmse)))
                .collect();
            if path.len() > 1 {
                let _ = writeln!(
                    s,
                    "<polyline points=\"{}\" fill=\"none\" stroke=\"#333\" stroke-width=\"1.5\"/>",
                    path.join(" ")
                );
            }
            for r in &rows {
                let (cx, cy) = (x(r.gpu_ms), y(r.error.rmse));
                let _ = writeln!(
                    s,
                    "<circle cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"{}\" fill=\"{}\" stroke=\"{}\" stroke-width=\"1.5\"/>",
                    if r.pareto { 5 } else { 3 },
                    colour(r.lookup),
                    if r.pareto { "black" } else { "none" }
                );
                if r.pareto {
                    let label = if r.lookup == Lookup::Trace {
                        "trace".to_string()
                    } else {
                        format!("{} {} {}", r.lookup.name(), r.strategy.name(), r.cube_size)
                    };
                    let _ = writeln!(
                        s,
                        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\">{label}</text>",
                        cx + 7.0,
                        cy - 6.0
                    );
                }
            }
            for (i, l) in Lookup::ALL.iter().enumerate() {
                let ly = top + 20.0 + i as f64 * 18.0;
                let _ = writeln!(
                    s,
                    "<circle cx=\"{}\" cy=\"{ly}\" r=\"4\" fill=\"{}\"/><text x=\"{}\" y=\"{}\">{}</text>",
                    ml + pw + 20.0,
                    colour(*l),
                    ml + pw + 30.0,
                    ly + 4.0,
                    l.name()
                );
            }
            let _ = writeln!(
                s,
                "<text x=\"{}\" y=\"{}\">outlined: Pareto front</text>",
                ml + pw + 14.0,
                top + 20.0 + 4.0 * 18.0 + 4.0
            );
        }
        s.push_str("</svg>\n");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(gpu: f64, rmse: f64) -> BenchRow {
        BenchRow {
            scene: "s".into(),
            strategy: Strategy::Multiview,
            lookup: Lookup::Infinite,
            cube_size: 64,
            bounces: 1,
            no_skip: false,
            gpu_ms: gpu,
            cpu_ms: 0.1,
            faces: 6,
            face_gpu_ms: Some(gpu / 6.0),
            error: Metrics {
                rmse,
                psnr: 20.0,
                ssim: 0.9,
                flip: 0.1,
                pixels: 10,
            },
            pareto: false,
        }
    }

    #[test]
    fn pareto_keeps_only_settings_nothing_beats_on_both() {
        let mut rows = vec![
            row(1.0, 0.5),
            row(2.0, 0.2),
            row(3.0, 0.3),
            row(4.0, 0.1),
            row(2.0, 0.2),
        ];
        mark_pareto(&mut rows);
        assert_eq!(
            rows.iter().map(|r| r.pareto).collect::<Vec<_>>(),
            vec![true, true, false, true, true]
        );
    }

    #[test]
    fn each_bounce_count_has_its_own_panel() {
        let mut two = row(1.0, 0.5);
        two.bounces = 2;
        let report = BenchReport {
            device: "d".into(),
            width: 8,
            height: 6,
            rows: vec![row(1.0, 0.5), two],
            references: vec![],
        };
        let svg = report.svg();
        assert!(svg.contains("s, bounces 1 —") && svg.contains("s, bounces 2 —"));
    }

    #[test]
    fn json_table_and_plot_carry_every_row() {
        let mut rows = vec![row(1.0, 0.5), row(2.0, 0.2)];
        mark_pareto(&mut rows);
        let report = BenchReport {
            device: "dev \"x\"".into(),
            width: 8,
            height: 6,
            rows,
            references: vec![SceneReference {
                scene: "s (bounces 1)".into(),
                spp: 4,
                seconds: 0.5,
            }],
        };
        let json = report.to_json();
        assert!(json.contains("\"device\": \"dev \\\"x\\\"\""), "{json}");
        assert_eq!(json.matches("\"lookup\": \"infinite\"").count(), 2);
        assert!(json.contains("\"rmse\": 0.500000"));
        assert_eq!(report.table().lines().filter(|l| l.starts_with("s ")).count(), 2);
        let svg = report.svg();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("<circle").count(), 2 + Lookup::ALL.len());
        assert!(svg.contains("reference 500 ms"));
    }
}
