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
    /// With `Renderer::capture_rounds`: every cube probe each round rendered,
    /// as that round left it (empty otherwise).
    pub round_probes: Vec<RoundProbe>,
}

/// A probe as one bounce round left it (`render --dump-probes`).
#[derive(Debug, Clone)]
pub struct RoundProbe {
    /// 1-based.
    pub round: usize,
    /// Index into the plan's probes.
    pub probe: usize,
    /// A cube probe: six RGBA f32 faces, +X, -X, +Y, -Y, +Z, -Z, each
    /// `size` squared. A planar probe: one RGBA f32 image of `size`, rows
    /// top to bottom as the main view's pixels (texel (x, y) is what its
    /// pixel (x, y) samples).
    pub faces: Vec<Vec<f32>>,
    /// (width, height) of each image.
    pub size: (u32, u32),
    pub planar: bool,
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
    /// Lookup `hybrid`'s traced pixels by why the probe could not answer:
    /// behind a stored surface, at a silhouette, out of steps, a mirror met,
    /// passed behind what the probe saw in front (hidden from its centre),
    /// the probe's texels too coarse for the pixel at the hit.
    pub traced_why: [usize; 6],
    /// With a trace pass: the rays appended to its list (by the march pass,
    /// and by fragments that marched in place past a full march list).
    pub rays: Option<u32>,
}

impl LookupCounts {
    /// Counts the flags the mesh shader leaves in the main pass's alpha.
    pub fn of(rgba: &[f32]) -> LookupCounts {
        let mut c = LookupCounts::default();
        for p in rgba.chunks_exact(4) {
            c.mirror_pixels += usize::from(Self::is_mirror(p[3]));
            c.traced_pixels += usize::from(Self::is_traced(p[3]));
            if let Some(why) = Self::hybrid_why(p[3]) {
                c.traced_why[why] += 1;
            }
        }
        c
    }

    /// Whether a main-pass alpha flags a mirror pixel: 1 looked up, 2 traced,
    /// 3 + why hybrid traced (glsl/include/mesh_fragment.glsl).
    pub fn is_mirror(flag: f32) -> bool {
        flag == 1.0 || Self::is_traced(flag)
    }

    /// Whether a main-pass alpha flags a pixel that traced its ray.
    pub fn is_traced(flag: f32) -> bool {
        flag == 2.0 || Self::hybrid_why(flag).is_some()
    }

    /// Why lookup `hybrid` traced a pixel (an index of `traced_why`), if it did.
    pub fn hybrid_why(flag: f32) -> Option<usize> {
        ((3.0..=8.0).contains(&flag) && flag.fract() == 0.0).then(|| flag as usize - 3)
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

#[cfg(test)]
mod tests {
    use super::LookupCounts;

    #[test]
    fn the_counts_read_every_flag_the_main_pass_writes_and_nothing_else() {
        // One pixel of each: not a mirror (0), looked up (1), traced (2),
        // hybrid's six reasons (3 to 8: behind, silhouette, steps, mirror,
        // hidden, coarse), and values no finished pixel holds (9, 8.5, an
        // owned flag 1 + 8 (index + 1)).
        let flags = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 8.5, 17.0];
        let rgba: Vec<f32> = flags.iter().flat_map(|&a| [0.0, 0.0, 0.0, a]).collect();
        let c = LookupCounts::of(&rgba);
        assert_eq!(c.mirror_pixels, 8);
        assert_eq!(c.traced_pixels, 7);
        assert_eq!(c.traced_why, [1, 1, 1, 1, 1, 1]);
        assert_eq!(LookupCounts::hybrid_why(8.0), Some(5), "coarse is the last reason");
    }
}
