//! What a finished frame hands back: its picture, what it rendered and
//! skipped, how its mirror pixels were shaded, its rounds and its timings.

use super::gpu::timing::PassTiming;
use super::plan::Work;
use crate::output::LinearImage;

/// A rendered frame: linear RGBA f32 at the supersampled size, rows top to bottom.
#[derive(Debug, Clone)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<f32>,
    /// The supersampling factor the frame was rendered at.
    pub ssaa: u32,
    /// Probe faces rendered for this frame.
    pub faces_rendered: usize,
    /// What the frame rendered and what it skipped.
    pub work: Work,
    /// How the main pass shaded its mirror pixels (supersampled pixels).
    pub lookups: LookupCounts,
    pub rounds: RoundsReport,
    pub timing: FrameTiming,
}

impl Frame {
    /// The picture at the output size: each ssaa x ssaa block box-filtered.
    pub fn image(&self) -> LinearImage {
        LinearImage::downsample(self.width, self.height, &self.rgba, self.ssaa)
    }
}

/// Mirror pixels of the main pass (at the supersampled size) by how they
/// were shaded: from a probe, or by tracing the ray (lookup "trace", and
/// "hybrid" where the probe cannot answer).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LookupCounts {
    pub mirror_pixels: usize,
    pub traced_pixels: usize,
}

impl LookupCounts {
    /// Counts the flags the mesh shader leaves in the main pass's alpha.
    pub fn of(rgba: &[f32]) -> LookupCounts {
        let mut c = LookupCounts::default();
        for p in rgba.chunks_exact(4) {
            // 1: looked up, 2: traced (glsl/include/mesh_fragment.glsl).
            if p[3] == 1.0 || p[3] == 2.0 {
                c.mirror_pixels += 1;
            }
            if p[3] == 2.0 {
                c.traced_pixels += 1;
            }
        }
        c
    }

    /// The share of mirror pixels traced (None: no mirror pixel).
    pub fn traced_fraction(&self) -> Option<f64> {
        (self.mirror_pixels > 0).then(|| self.traced_pixels as f64 / self.mirror_pixels as f64)
    }
}

/// What a frame cost.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameTiming {
    /// GPU time of the whole frame (timestamps), when the device has them
    /// (with `converge`, the sum of its rounds and its main pass).
    pub gpu_ms: Option<f64>,
    /// GPU time of each bounce round (all its probe faces).
    pub round_gpu_ms: Vec<f64>,
    /// GPU time of the main pass (its sky included).
    pub main_gpu_ms: Option<f64>,
    /// Every timed pass in recording order: probe faces (or probe passes),
    /// rounds and the main pass (one figure, its sky included).
    pub passes: Vec<PassTiming>,
    /// CPU time to plan the frame and record its commands.
    pub cpu_ms: f64,
    /// Of `cpu_ms`, the time to plan and fill the frame's data.
    pub plan_ms: f64,
}

/// How many bounce rounds ran and why they stopped there.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundsReport {
    pub run: usize,
    pub planned: usize,
    /// With `converge`: the largest texel change of each round from the second on.
    pub changes: Vec<f32>,
    pub reason: String,
}
