//! `cubeflect profile`: what each frame of a scene costs, pass by pass. GPU
//! timestamps around every probe face (per-face rendering) or probe pass
//! (multiview, layered), every bounce round and the main pass as a whole; CPU
//! time to plan and record; the work each frame did and skipped. Reported as a
//! table (median, min, max over the frames), JSON, and a Chrome trace-event
//! file that Perfetto and chrome://tracing open.

use crate::error::Result;
use crate::render::frame::passes::PassKind;
use crate::render::gpu::timing::PassTiming;
use crate::render::plan::Work;
use crate::render::FRAMES_IN_FLIGHT;
use crate::scene::Strategy;
use crate::{prepare, Job};
use serde_json::{json, Value};
use std::cell::RefCell;
use std::fmt::Write as _;
use std::time::Instant;

/// One profiled frame.
#[derive(Debug, Clone)]
pub struct FrameProfile {
    pub index: usize,
    /// Scene time, in seconds.
    pub time: f64,
    pub gpu_ms: Option<f64>,
    pub cpu_ms: f64,
    pub plan_ms: f64,
    pub rounds: usize,
    pub work: Work,
    pub lookups: crate::render::LookupCounts,
    pub passes: Vec<PassTiming>,
    /// On the profile's clock (ms since it began): when the frame's submit
    /// began and ended, and when the host waited for it and read it back.
    pub submitted_at_ms: f64,
    pub submit_ms: f64,
    pub finish_at_ms: f64,
    pub finish_ms: f64,
}

impl FrameProfile {
    /// The triangles the frame drew: its passes', not counting the rounds
    /// that hold them twice.
    pub fn triangles(&self) -> u64 {
        crate::render::gpu::timing::triangles_drawn(&self.passes)
    }
}

#[derive(Debug, Clone)]
pub struct ProfileReport {
    pub device: String,
    pub scene: String,
    pub strategy: Strategy,
    pub frames: Vec<FrameProfile>,
}

/// Renders `frames` frames of the job's scene, frame i at `time + i / fps`,
/// two in flight, and times them.
pub fn profile(job: &Job, frames: u32, fps: f64) -> Result<ProfileReport> {
    crate::check_frames(frames, fps)?;
    let (mut scene, device, mut renderer) = prepare(job)?;
    let start = Instant::now();
    let ms = |t: Instant| (t - start).as_secs_f64() * 1e3;
    let mut out: Vec<FrameProfile> = Vec::new();
    // Per frame submitted: its scene time, when its submit began, how long it took.
    let submitted: RefCell<Vec<(f64, f64, f64)>> = RefCell::new(Vec::new());
    renderer.run_frames(
        frames as usize,
        FRAMES_IN_FLIGHT,
        |r, i| {
            let time = job.time + i as f64 / fps;
            scene.set_time(time);
            let t0 = Instant::now();
            r.submit(&scene)?;
            submitted
                .borrow_mut()
                .push((time, ms(t0), t0.elapsed().as_secs_f64() * 1e3));
            Ok(())
        },
        |index, frame, began| {
            let (time, at, dur) = submitted.borrow()[index];
            out.push(FrameProfile {
                index,
                time,
                gpu_ms: frame.timing.gpu_ms,
                cpu_ms: frame.timing.cpu_ms,
                plan_ms: frame.timing.plan_ms,
                rounds: frame.rounds.run,
                work: frame.work,
                lookups: frame.lookups,
                passes: frame.timing.passes,
                submitted_at_ms: at,
                submit_ms: dur,
                finish_at_ms: ms(began),
                finish_ms: began.elapsed().as_secs_f64() * 1e3,
            });
            Ok(())
        },
    )?;
    let report = ProfileReport {
        device: format!("{} ({})", device.info.name, device.info.driver_info),
        scene: job.scene.display().to_string(),
        strategy: renderer.strategy(),
        frames: out,
    };
    drop(renderer);
    crate::vk::Device::close(device)?;
    Ok(report)
}

/// (median, min, max); NaN for no values.
fn spread(mut v: Vec<f64>) -> (f64, f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[0], v[v.len() - 1])
}

impl ProfileReport {
    /// Passes by name in first-seen order, with every frame's time and
    /// triangles for them.
    fn by_pass(&self) -> Vec<(String, PassKind, Vec<f64>, Vec<f64>)> {
        let mut rows: Vec<(String, PassKind, Vec<f64>, Vec<f64>)> = Vec::new();
        for f in &self.frames {
            for p in &f.passes {
                let triangles = p.triangles as f64;
                match rows.iter_mut().find(|r| r.0 == p.name) {
                    Some(r) => {
                        r.2.push(p.gpu_ms);
                        r.3.push(triangles);
                    }
                    None => rows.push((p.name.clone(), p.kind, vec![p.gpu_ms], vec![triangles])),
                }
            }
        }
        rows
    }

    pub fn table(&self) -> String {
        let mut s = format!(
            "device: {}\nscene: {}\nstrategy: {}, {} frame(s)\n",
            self.device,
            self.scene,
            self.strategy.name(),
            self.frames.len()
        );
        if self.strategy != Strategy::PerFace {
            let _ = writeln!(
                s,
                "note: {} renders all six faces of a probe in one pass: probe passes are timed, a per-face share is not measured",
                self.strategy.name()
            );
        }
        let _ = writeln!(
            s,
            "{:<44} {:>6} {:>10} {:>10} {:>10} {:>12}",
            "pass", "kind", "median ms", "min ms", "max ms", "triangles"
        );
        for (name, kind, times, triangles) in self.by_pass() {
            let (med, min, max) = spread(times);
            let (tri, _, _) = spread(triangles);
            let _ = writeln!(
                s,
                "{name:<44} {:>6} {med:>10.3} {min:>10.3} {max:>10.3} {tri:>12}",
                kind.name()
            );
        }
        let rows: [(&str, Vec<f64>); 4] = [
            ("frame GPU", self.frames.iter().filter_map(|f| f.gpu_ms).collect()),
            (
                "frame CPU (plan + record)",
                self.frames.iter().map(|f| f.cpu_ms).collect(),
            ),
            ("  plan", self.frames.iter().map(|f| f.plan_ms).collect()),
            ("  record", self.frames.iter().map(|f| f.cpu_ms - f.plan_ms).collect()),
        ];
        for (name, v) in rows {
            let (med, min, max) = spread(v);
            let _ = writeln!(s, "{name:<44} {:>6} {med:>10.3} {min:>10.3} {max:>10.3}", "");
        }
        let _ = writeln!(
            s,
            "frame  time   GPU ms  probes r/s  faces r/s   draws issued/culled  mirror px traced/all  rays  triangles"
        );
        for f in &self.frames {
            let w = &f.work;
            let _ = writeln!(
                s,
                "{:>5} {:>6.3} {:>8} {:>5}/{:<5} {:>5}/{:<5} {:>8}/{:<8} {:>9}/{:<9} {:>6} {:>10}",
                f.index,
                f.time,
                f.gpu_ms.map_or("-".into(), |g| format!("{g:.3}")),
                w.probes_rendered,
                w.probes_total - w.probes_rendered,
                w.faces_rendered,
                w.faces_skipped,
                w.draws_issued,
                w.draws_culled,
                f.lookups.traced_pixels,
                f.lookups.mirror_pixels,
                f.lookups.rays.map_or("-".into(), |r| r.to_string()),
                f.triangles(),
            );
        }
        s
    }

    pub fn to_json(&self) -> Value {
        let frames: Vec<Value> = self
            .frames
            .iter()
            .map(|f| {
                let w = &f.work;
                json!({
                    "index": f.index,
                    "time": f.time,
                    "gpu_ms": f.gpu_ms,
                    "cpu_ms": f.cpu_ms,
                    "plan_ms": f.plan_ms,
                    "rounds": f.rounds,
                    "probes": {"total": w.probes_total, "rendered": w.probes_rendered,
                               "skipped": w.probes_total - w.probes_rendered},
                    "faces": {"rendered": w.faces_rendered, "skipped": w.faces_skipped, "texels": w.texels_rendered},
                    "draws": {"issued": w.draws_issued, "culled": w.draws_culled},
                    "mirror_pixels": {"total": f.lookups.mirror_pixels, "traced": f.lookups.traced_pixels,
                                      "traced_fraction": f.lookups.traced_fraction(),
                                      "traced_why": {"behind": f.lookups.traced_why[0], "silhouette": f.lookups.traced_why[1],
                                                     "steps": f.lookups.traced_why[2], "mirror": f.lookups.traced_why[3],
                                                     "hidden": f.lookups.traced_why[4], "coarse": f.lookups.traced_why[5]}},
                    "rays": f.lookups.rays,
                    "triangles": f.triangles(),
                    "passes": f.passes.iter().map(|p| json!({
                        "name": p.name, "kind": p.kind.name(), "gpu_ms": p.gpu_ms,
                        "start_ms": p.start_ms, "triangles": p.triangles,
                    })).collect::<Vec<_>>(),
                })
            })
            .collect();
        json!({
            "device": self.device,
            "scene": self.scene,
            "strategy": self.strategy.name(),
            "frames": frames,
        })
    }

    /// Chrome trace events: pid 1 is the GPU (each frame's passes, placed from
    /// the later of its submission and the previous frame's end: Vulkan does
    /// not tie the two clocks together here), pid 2 the CPU (plan, record,
    /// wait and read back). Times in microseconds.
    pub fn trace(&self) -> Value {
        let us = |ms: f64| (ms * 1e3).round() as i64;
        let mut events = vec![
            json!({"ph": "M", "pid": 1, "name": "process_name", "args": {"name": "GPU"}}),
            json!({"ph": "M", "pid": 2, "name": "process_name", "args": {"name": "CPU"}}),
        ];
        let mut gpu_free = 0.0f64;
        for f in &self.frames {
            let submit_end = f.submitted_at_ms + f.submit_ms;
            let cpu = [
                (format!("plan frame {}", f.index), f.submitted_at_ms, f.plan_ms),
                (
                    format!("record frame {}", f.index),
                    f.submitted_at_ms + f.plan_ms,
                    (f.submit_ms - f.plan_ms).max(0.0),
                ),
                (
                    format!("wait and read back frame {}", f.index),
                    f.finish_at_ms,
                    f.finish_ms,
                ),
            ];
            for (name, at, dur) in cpu {
                events.push(
                    json!({"ph": "X", "pid": 2, "tid": 1, "name": name, "ts": us(at), "dur": us(dur), "cat": "cpu"}),
                );
            }
            let begin = submit_end.max(gpu_free);
            for p in &f.passes {
                // Rounds enclose their probe passes: a track of their own.
                let tid = if p.kind == PassKind::Round { 2 } else { 1 };
                events.push(json!({
                    "ph": "X", "pid": 1, "tid": tid, "name": p.name, "cat": p.kind.name(),
                    "ts": us(begin + p.start_ms), "dur": us(p.gpu_ms),
                    "args": {"frame": f.index},
                }));
            }
            gpu_free = begin + f.gpu_ms.unwrap_or(0.0);
        }
        json!({"traceEvents": events, "displayTimeUnit": "ms"})
    }
}
