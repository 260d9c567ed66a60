//! `bench --budgets`: what a probe budget costs in accuracy. A moving scene
//! renders a run of frames under each budget (probes kept from frame to
//! frame, as a viewer keeps them), the budgets interleaved frame by frame;
//! each frame is timed and measured against the reference rendered at its
//! own time, inside the mirrors.

use super::spread::Spread;
use crate::error::{Error, Result};
use crate::reference::render_reference;
use crate::render::Renderer;
use crate::scene::Scene;
use crate::vk::Device;
use serde_json::json;
use std::fmt::Write as _;
use std::sync::Arc;

/// One budget over the run (frame 0, which renders every probe whole, left out).
#[derive(Debug, Clone)]
pub struct StalenessRow {
    pub scene: String,
    /// None: no budget.
    pub budget: Option<u32>,
    pub gpu_ms: Spread,
    /// Probe faces rendered a frame.
    pub faces: Spread,
    /// In-mirror PSNR against each frame's reference (None: no mirror in view).
    pub psnr_mirror: Option<Spread>,
    pub psnr: Spread,
    /// Scored on linear values (`bench --linear`), else on 8-bit codes.
    pub linear: bool,
}

/// The frames `1..frames` of `scene` at `fps`, under each budget, scored as
/// the bench scores (`linear`: on linear values, else on the displayed
/// 8-bit codes, through the scene's exposure and tone map).
pub fn sweep(
    device: &Arc<Device>,
    scene: &Scene,
    (budgets, frames, fps, spp, linear): (&[u32], u32, f64, u32, bool),
    progress: &impl Fn(&str),
) -> Result<Vec<StalenessRow>> {
    if frames < 2 {
        return Err(Error::BadInput("--staleness-frames must be at least 2".into()));
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(Error::BadInput(format!("--fps must be a positive number, got {fps}")));
    }
    // 0 stands for no budget.
    let mut settings = Vec::new();
    for &b in budgets {
        let mut s = scene.clone();
        s.render.probe_budget = (b > 0).then_some(b);
        if let Some(b) = s.render.probe_budget {
            if b < crate::scene::MIN_PROBE_BUDGET {
                return Err(Error::BadInput(format!(
                    "--budgets: {b} is below {}, one whole cube probe (0: no budget)",
                    crate::scene::MIN_PROBE_BUDGET
                )));
            }
        }
        let renderer = Renderer::new(device, &s)?;
        settings.push((s, renderer, Vec::new(), Vec::new(), Vec::new(), Vec::new()));
    }
    let mut scene = scene.clone();
    for i in 0..frames {
        let time = i as f64 / fps;
        scene.set_time(time);
        let reference = if i > 0 {
            progress(&format!(
                "{}: frame {i} at {time:.3} s, reference",
                scene.path.display()
            ));
            let r = render_reference(device, &scene, spp)?;
            let mask = r.mirror_mask();
            Some((r.image, mask))
        } else {
            None
        };
        for (s, renderer, gpu, faces, mirror, whole) in &mut settings {
            s.set_time(time);
            let frame = renderer.render(s)?;
            let Some((image, mask)) = &reference else { continue };
            gpu.push(frame.timing.gpu_ms.unwrap_or(f64::NAN));
            faces.push(frame.faces_rendered as f64);
            let (w, m) = super::score::score(&frame.image(), image, mask, linear, &s.render.display)?;
            whole.push(w.psnr);
            mirror.extend(m.map(|m| m.psnr));
        }
    }
    Ok(settings
        .into_iter()
        .map(|(s, _, gpu, faces, mirror, whole)| StalenessRow {
            scene: scene.path.display().to_string(),
            budget: s.render.probe_budget,
            gpu_ms: Spread::of(gpu),
            faces: Spread::of(faces),
            psnr_mirror: (!mirror.is_empty()).then(|| Spread::of(mirror)),
            psnr: Spread::of(whole),
            linear,
        })
        .collect())
}

/// The table: one line per scene and budget.
pub fn table(rows: &[StalenessRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<32} {:>7} {:>26} {:>20} {:>26} {:>8}",
        "scene", "budget", "gpu ms min / median / max", "faces min/med/max", "psnr_m min / median / max", "psnr"
    );
    for r in rows {
        let m = r
            .psnr_mirror
            .map_or("-".into(), |m| format!("{:.2} / {:.2} / {:.2}", m.min, m.median, m.max));
        let _ = writeln!(
            s,
            "{:<32} {:>7} {:>26} {:>20} {:>26} {:>8.2}",
            r.scene,
            r.budget.map_or("none".into(), |b| b.to_string()),
            format!("{:.2} / {:.2} / {:.2}", r.gpu_ms.min, r.gpu_ms.median, r.gpu_ms.max),
            format!("{} / {} / {}", r.faces.min, r.faces.median, r.faces.max),
            m,
            r.psnr.median
        );
    }
    s.push_str(
        "Frames after the first, probes kept from frame to frame; psnr_m: inside the mirrors against the reference at each frame's time",
    );
    s.push_str(if rows.iter().any(|r| r.linear) {
        "; scored on linear values.\n"
    } else {
        "; scored on the displayed 8-bit codes.\n"
    });
    s
}

pub fn to_json(rows: &[StalenessRow]) -> serde_json::Value {
    rows.iter()
        .map(|r| {
            json!({
                "scene": r.scene, "budget": r.budget, "gpu_ms": r.gpu_ms.to_json(), "faces": r.faces.to_json(),
                "psnr_mirror": r.psnr_mirror.map(|m| m.to_json()), "psnr": r.psnr.to_json(), "linear": r.linear,
            })
        })
        .collect()
}
