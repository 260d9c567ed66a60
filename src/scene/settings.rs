//! How a scene is rendered: the `[render]` table and the command line's
//! overrides of it, with where each value came from (for messages).

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// A framebuffer per cube face, sharing one depth image: six passes per probe.
    PerFace,
    /// One multiview render pass (view mask 0b111111) writes all six faces.
    Multiview,
    /// One pass over a six-layer framebuffer, each draw instanced six times and
    /// the vertex shader writing gl_Layer.
    Layered,
}

impl Strategy {
    pub const ALL: [Strategy; 3] = [Self::PerFace, Self::Multiview, Self::Layered];
    pub const NAMES: &'static [&'static str] = &["per-face", "multiview", "layered"];
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|x| x.name() == s)
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::PerFace => "per-face",
            Self::Multiview => "multiview",
            Self::Layered => "layered",
        }
    }
}

/// How linear radiance becomes an 8-bit picture (PNG, GIF, the viewer's
/// window). An `.exr` output is the linear image itself and takes neither.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ToneMap {
    /// Clamp to [0, 1], then encode sRGB: the picture before tone mapping
    /// existed, bit for bit.
    Clamp,
    /// Narkowicz's fit of the ACES filmic curve (2015), then sRGB.
    Aces,
}

impl ToneMap {
    pub const ALL: [ToneMap; 2] = [Self::Clamp, Self::Aces];
    pub const NAMES: &'static [&'static str] = &["clamp", "aces"];
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|x| x.name() == s)
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::Clamp => "clamp",
            Self::Aces => "aces",
        }
    }
}

/// `[render] exposure` and `tonemap`: what an 8-bit output does with the
/// linear picture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Display {
    /// Stops: the linear picture is scaled by 2^exposure before the tone map.
    pub exposure: f64,
    pub tonemap: ToneMap,
}

impl Default for Display {
    fn default() -> Self {
        Display {
            exposure: 0.0,
            tonemap: ToneMap::Clamp,
        }
    }
}

/// The largest exposure either way, in stops.
pub const MAX_EXPOSURE: f64 = 32.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lookup {
    /// Sample the cube with the reflected direction alone (environment at infinity).
    Infinite,
    /// Parallax-corrected local cubemap (Lagarde & Zanuttini 2012): intersect the
    /// reflected ray with a proxy box and sample toward the hit from the probe centre.
    Box,
    /// Distance impostors (Szirmay-Kalos et al. 2005): the probe also stores the
    /// distance to what each texel sees, and the ray is searched against it.
    Distance,
    /// No probes: each mirror pixel traces its reflected ray through the BVH.
    Trace,
    /// The probe's distances in a min/max pyramid, marched exactly to the
    /// first crossing; where the probe cannot answer (the ray passes behind
    /// what the probe centre saw) the pixel traces its ray as `Trace` does.
    Hybrid,
}

impl Lookup {
    pub const ALL: [Lookup; 5] = [Self::Infinite, Self::Box, Self::Distance, Self::Trace, Self::Hybrid];
    pub const NAMES: &'static [&'static str] = &["infinite", "box", "distance", "trace", "hybrid"];
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|x| x.name() == s)
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::Infinite => "infinite",
            Self::Box => "box",
            Self::Distance => "distance",
            Self::Trace => "trace",
            Self::Hybrid => "hybrid",
        }
    }

    /// Mirrors in the main pass may trace rays through the BVH.
    pub fn traces(self) -> bool {
        matches!(self, Self::Trace | Self::Hybrid)
    }
}

/// The smallest probe `cube_size = "auto"` gives.
pub const AUTO_CUBE_MIN: u32 = 16;
/// The largest probe `cube_size = "auto"` gives.
pub const AUTO_CUBE_MAX: u32 = 256;

/// Where a render setting came from, for messages ("scenes/a.toml:7:1" or "--width").
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RenderOrigins {
    pub width: String,
    pub height: String,
    pub ssaa: String,
    pub cube_size: String,
    /// The strategy was asked for (by the file or a flag), not defaulted.
    pub strategy_chosen: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub ssaa: u32,
    /// Per-face resolution of every probe; with `cube_auto`, the largest.
    pub cube_size: u32,
    /// `cube_size = "auto"`: each probe's size follows its reflector's size
    /// on screen, from `AUTO_CUBE_MIN` to `cube_size` in powers of two below it.
    pub cube_auto: bool,
    pub bounces: u32,
    pub strategy: Strategy,
    pub lookup: Lookup,
    /// Stop the bounce rounds once no probe texel changes by more than this.
    pub converge: Option<f64>,
    /// The side of a planar probe's image relative to the supersampled
    /// output's (1: one texel per supersampled pixel).
    pub planar_scale: f64,
    /// Lookup "hybrid" traces a ray whose probe texel, where the ray meets
    /// what the probe stored, is wider than this many of the pixel's
    /// footprints there (`texel_pixels`, `--texel-pixels`; 0: never).
    pub texel_pixels: f64,
    /// Render everything: no culling, no reuse of earlier probes (`--no-skip`,
    /// the picture every skip is checked against).
    pub no_skip: bool,
    /// Lookup "hybrid" marches its rays and traces the ones its probes cannot
    /// answer in the main pass (`--trace-in-place`) instead of in the march
    /// and trace passes: the picture those passes are checked against.
    pub trace_in_place: bool,
    /// Draw every mesh at full detail (`--no-lod`): the picture levels of
    /// detail are checked against.
    pub no_lod: bool,
    /// No mirror traces itself first (`--no-self`), whatever its
    /// `[object.probe] self` says: the picture without self-reflection.
    pub no_self: bool,
    /// `probe_budget = { faces = N }` (`--probe-budget N`): at most N probe
    /// faces rendered a frame, the rest keep their last image (see
    /// src/render/plan/budget.rs). None: no cap.
    pub probe_budget: Option<u32>,
    pub display: Display,
    pub origin: RenderOrigins,
}

/// Command-line values that replace the scene's `[render]` keys.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RenderOverrides {
    pub width: Option<i64>,
    pub height: Option<i64>,
    pub ssaa: Option<i64>,
    pub cube_size: Option<i64>,
    /// `--cube-size auto` (a number in `cube_size` turns it off).
    pub cube_auto: bool,
    pub bounces: Option<i64>,
    pub strategy: Option<String>,
    pub lookup: Option<String>,
    pub converge: Option<f64>,
    pub planar_scale: Option<f64>,
    pub texel_pixels: Option<f64>,
    pub no_skip: bool,
    pub trace_in_place: bool,
    pub no_lod: bool,
    pub no_self: bool,
    pub probe_budget: Option<i64>,
    /// `--exposure STOPS`.
    pub exposure: Option<f64>,
    /// `--tonemap clamp|aces`.
    pub tonemap: Option<String>,
}

/// The smallest probe budget: one whole cube probe, so a probe that comes
/// into view can always be rendered whole.
pub const MIN_PROBE_BUDGET: u32 = 6;
/// The largest: more faces than any scene here renders in a frame.
pub const MAX_PROBE_BUDGET: u32 = 1 << 20;

/// The largest `planar_scale`: a planar probe four times the output's side.
pub const MAX_PLANAR_SCALE: f64 = 4.0;

/// `texel_pixels` unless the scene or `--texel-pixels` says otherwise. At
/// 160x120, ssaa 4, it brings `obj`'s mirror cube within 0.3 dB of trace at
/// cube 128 and 256, where 2 left it 2.1 dB short at 256, and below 1 the
/// balls of default, room and two_mirrors trace their textured floors
/// (9-10% of their mirror pixels at 0.5, against 1-3%), where trace's one
/// sample per ray is no closer to the reference (README, "Where the probe
/// is too coarse").
pub const DEFAULT_TEXEL_PIXELS: f64 = 1.5;
/// The largest `texel_pixels`: past it the test hardly ever traces.
pub const MAX_TEXEL_PIXELS: f64 = 1024.0;

impl RenderSettings {
    /// The planar probes' image size: the supersampled output times
    /// `planar_scale`, at least one texel.
    pub fn planar_extent(&self) -> (u32, u32) {
        let side = |s: u32| ((s as f64 * self.ssaa as f64 * self.planar_scale).round() as u32).max(1);
        (side(self.width), side(self.height))
    }
}
