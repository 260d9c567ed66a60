//! Dynamic cubemap probes in one cube-map array image: slot s of probe p is
//! the cube at layers (s * probes + p) * 6 .. + 6, so each slot's probes form
//! one contiguous `samplerCubeArray` view (round k samples the slot it does not
//! write). Three strategies render a probe's faces:
//! - per-face: a 2D view and a framebuffer per face, six passes sharing one
//!   depth image (the render pass's external dependency orders their depth
//!   writes), each drawing only the objects that face sees;
//! - multiview: one pass with view mask 0b111111 into a 2D-array view of the
//!   cube and a six-layer depth image; the vertex shader picks the face with
//!   gl_ViewIndex;
//! - layered: one pass over a six-layer framebuffer, every draw instanced over
//!   the faces it meets, the vertex shader writing gl_Layer = gl_InstanceIndex.

use super::distance::DistancePyramid;
use super::images::{clear_for_sampling, slot_views, SlotView};
use super::view::{record_view, ViewInputs, ViewTarget, SKY_ONCE};
use crate::error::Result;
use crate::gpu_scene::camera::{level_size, CubeFace, DepthRange, ALL_FACES};
use crate::gpu_scene::texture::{upload_textures, Upload};
use crate::render::frame::data::DrawCall;
use crate::render::frame::layout::{first_layer, ProbeLayout};
use crate::scene::Strategy;
use crate::vk::image::SHADER_READ;
use crate::vk::pipeline::{Framebuffer, RenderPass};
use crate::vk::{Cmd, Device, Image, ImageDesc, Sampler, Texture};
use ash::vk;
use std::collections::HashMap;
use std::ops::Range;
use std::sync::Arc;

pub const PROBE_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// Layers of the shared probe depth image: per-face passes run one after
/// another and share one; the single-pass strategies need one per face.
pub fn depth_layers(strategy: Strategy) -> u32 {
    if strategy == Strategy::PerFace {
        1
    } else {
        6
    }
}

pub struct ProbeTargets {
    pub strategy: Strategy,
    /// The face size of mip level 0; level l is `size >> l`.
    pub size: u32,
    /// Mip levels of the array: 1, or more with `cube_size = "auto"` (a
    /// probe renders into and is sampled at the level its plan gives).
    pub levels: u32,
    /// Where each (slot, probe) cube lives in the array.
    pub layout: ProbeLayout,
    pub render_pass: RenderPass,
    /// Layered: the same pass keeping the colour of faces a render skips.
    keeping: Option<RenderPass>,
    /// Names of the reflectors, for debug labels.
    names: Vec<String>,
    /// None when there is no probe (no bounce, no mirror, or lookup "trace").
    array: Option<ProbeArray>,
    /// A black 1x1 cube array bound by passes that sample no probe (round 1,
    /// a scene without probes): never one whose layers a pass writes; and a
    /// view of it as a 2D array, bound where there are no distance pyramids.
    placeholder: (Texture, vk::ImageView, vk::ImageView),
    /// Bilinear within the level a lookup names (textureLod with an integer
    /// level), clamped at the edges (cube sampling is seamless anyway).
    pub sampler: Sampler,
    /// For the distance pyramids, which the shader texelFetches (R32F need
    /// not support linear filtering).
    pub nearest: Sampler,
    /// Multiview passes narrowed to the faces a probe needs, by face mask
    /// (made when a frame first needs them: render passes of different view
    /// masks are not compatible, so each has its own framebuffers).
    narrowed: HashMap<u8, RenderPass>,
}

struct ProbeArray {
    layout: ProbeLayout,
    image: Image,
    depth_view: vk::ImageView,
    /// Lookup "hybrid": every cube's distance pyramids.
    distances: Option<DistancePyramid>,
    /// Per slot, the cube-array view of every probe's cube in it.
    slot_views: Vec<vk::ImageView>,
    /// The one cache of attachments, keyed by (view mask, mip level): per
    /// (slot, probe) cube, one framebuffer per face (+X..-Z) with per-face
    /// rendering, else one. Mask `ALL_FACES` is the probe pass's (and the
    /// layered pass that keeps faces, which is compatible with it); a
    /// narrowed multiview mask, its own pass's. (ALL_FACES, 0) is made with
    /// the array, the others when a frame first needs them.
    framebuffers: HashMap<(u8, u32), Vec<Vec<Framebuffer>>>,
    /// Single-pass strategies: per mip level, per cube, the 2D-array view of
    /// its six faces (what every mask's framebuffers at that level attach).
    face_views: HashMap<u32, Vec<vk::ImageView>>,
    depth: Image,
}

impl ProbeTargets {
    /// `names` are the reflectors' names, one probe each, with `slots` cubes apiece.
    pub fn new(
        device: &Arc<Device>,
        strategy: Strategy,
        (size, levels): (u32, u32),
        names: &[String],
        slots: usize,
        hybrid: bool,
    ) -> Result<ProbeTargets> {
        let view_mask = if strategy == Strategy::Multiview {
            ALL_FACES as u32
        } else {
            0
        };
        // Lookup "hybrid" converts the depth each pass leaves: it is stored.
        let after = (vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL, hybrid);
        let formats = (PROBE_FORMAT, DEPTH_FORMAT);
        let render_pass = RenderPass::new(
            device,
            &format!("probe pass ({})", strategy.name()),
            formats,
            after,
            view_mask,
        )?;
        let keeping = if strategy == Strategy::Layered {
            Some(RenderPass::keeping_color(
                device,
                "probe pass (layered, some faces)",
                formats,
                after,
            )?)
        } else {
            None
        };
        let black = [0u8, 0, 0, 255];
        let mut t = upload_textures(device, &[Upload::solid("no probes (black cube array)", &black, 6)])?
            .pop()
            .expect("one texture per upload");
        let view = t.image.view("no probes", vk::ImageViewType::CUBE_ARRAY, 0, 6)?;
        let flat = t.image.view("no distances", vk::ImageViewType::TYPE_2D_ARRAY, 0, 6)?;
        let placeholder = (t, view, flat);
        let layout = ProbeLayout::new(names.len(), slots);
        let array = if names.is_empty() {
            None
        } else {
            let sizes = (size, levels);
            Some(ProbeArray::new(
                device,
                strategy,
                &render_pass,
                sizes,
                names,
                layout,
                hybrid,
            )?)
        };
        Ok(ProbeTargets {
            strategy,
            size,
            levels,
            sampler: Sampler::new(device, "probes", vk::SamplerAddressMode::CLAMP_TO_EDGE, true)?,
            nearest: Sampler::nearest(device, "probe distances")?,
            layout,
            render_pass,
            keeping,
            names: names.to_vec(),
            array,
            placeholder,
            narrowed: HashMap::new(),
        })
    }

    /// The cache key of a pass over the faces in `mask`: its own view mask
    /// for a narrowed multiview pass, else `ALL_FACES`.
    fn key(&self, mask: u8) -> u8 {
        if self.strategy == Strategy::Multiview {
            mask
        } else {
            ALL_FACES
        }
    }

    /// Makes, unless they exist, the framebuffers of (`mask`, `level`) and,
    /// multiview, the pass over the faces in `mask`.
    pub fn ensure(&mut self, device: &Arc<Device>, mask: u8, level: u32) -> Result<()> {
        let key = self.key(mask);
        if key != ALL_FACES && !self.narrowed.contains_key(&key) {
            let keep_depth = self.array.as_ref().is_some_and(|a| a.distances.is_some());
            let pass = RenderPass::new(
                device,
                &format!("probe pass (multiview {key:06b})"),
                (PROBE_FORMAT, DEPTH_FORMAT),
                (vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL, keep_depth),
                key as u32,
            )?;
            self.narrowed.insert(key, pass);
        }
        let Some(array) = &mut self.array else { return Ok(()) };
        if array.framebuffers.contains_key(&(key, level)) {
            return Ok(());
        }
        let pass = self.narrowed.get(&key).unwrap_or(&self.render_pass);
        let framebuffers = array.attachments(device, self.strategy, pass, (self.size, level, key), &self.names)?;
        array.framebuffers.insert((key, level), framebuffers);
        Ok(())
    }

    /// The multiview pass over the faces in `mask`, once `ensure` made it.
    pub fn narrowed_pass(&self, mask: u8) -> Option<&RenderPass> {
        self.narrowed.get(&mask)
    }

    /// The first layer of probe `probe`'s cube in `slot`.
    fn first_layer(&self, slot: usize, probe: usize) -> u32 {
        first_layer(self.layout.index(slot, probe))
    }

    /// The cube-array view of `slot` (every probe's cube, in probe order);
    /// None: the placeholder.
    pub fn slot_view(&self, slot: Option<usize>) -> vk::ImageView {
        match (&self.array, slot) {
            (Some(a), Some(s)) => a.slot_views[s],
            _ => self.placeholder.1,
        }
    }

    /// A cube-array view of every probe's cube in every slot (cube
    /// `slot * probes + probe`), for the roughness prefilter; None without probes.
    pub fn all_cubes_view(&mut self) -> Result<Option<vk::ImageView>> {
        let layers = self.layout.cube_layers();
        match &mut self.array {
            None => Ok(None),
            Some(a) => Ok(Some(a.image.view(
                "every probe cube",
                vk::ImageViewType::CUBE_ARRAY,
                0,
                layers,
            )?)),
        }
    }

    /// The distance pyramids of every slot (lookup "hybrid") and the layout
    /// they are in, else the placeholder.
    pub fn distance_view(&self) -> (vk::ImageView, vk::ImageLayout) {
        match self.array.as_ref().and_then(|a| a.distances.as_ref()) {
            Some(d) => (d.sampled, vk::ImageLayout::GENERAL),
            None => (self.placeholder.2, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL),
        }
    }

    /// Records one probe pass (`Op::Probe`): faces `faces` of `cube` at mip
    /// `level`, views `first_view`..+6 (+X..-Z); per-face rendering draws
    /// only `face`, with the calls that meet it. Labelled `name`.
    pub fn record_pass(
        &self,
        cmd: &Cmd<'_>,
        (cube, faces, face, level): (usize, u8, Option<CubeFace>, u32),
        (first_view, calls): (u32, &[DrawCall]),
        inputs: &ViewInputs<'_>,
        name: &str,
    ) -> u64 {
        let Some(array) = &self.array else { return 0 };
        let key = self.key(faces);
        let Some(framebuffers) = array.framebuffers.get(&(key, level)) else {
            panic!("probe faces {faces:06b} at level {level} recorded before `ensure` made them");
        };
        let fbs = &framebuffers[cube];
        // A layered pass over some faces keeps the others (its sky covers
        // every texel of the faces it draws, so nothing needs clearing); a
        // narrowed multiview pass has its own view mask.
        let render_pass = match (&self.keeping, self.narrowed.get(&key)) {
            (_, Some(narrowed)) => narrowed,
            (Some(keeping), None) if faces != ALL_FACES => keeping,
            _ => &self.render_pass,
        };
        let view = |fb: &Framebuffer, render_pass, first: u32, calls: &[(DrawCall, Range<u32>)], sky: &[Range<u32>]| {
            let target = ViewTarget {
                name,
                render_pass,
                framebuffer: fb,
                flip_y: false,
                area: None,
            };
            record_view(cmd, &target, inputs, first, calls, sky)
        };
        match (self.strategy, face) {
            (Strategy::PerFace, Some(face)) => {
                let f = face.layer();
                let drawn: Vec<_> = calls
                    .iter()
                    .filter(|c| c.faces & face.bit() != 0)
                    .map(|&c| (c, 0..1))
                    .collect();
                view(&fbs[f as usize], render_pass, first_view + f, &drawn, &SKY_ONCE)
            }
            // The vertex shader adds the face to the view index (gl_ViewIndex,
            // the face's bit in the view mask); every face of the pass sees the
            // union of the calls. A probe needing fewer faces uses the pass
            // whose view mask holds just those (`inputs` carries its pipelines).
            (Strategy::Multiview, _) => {
                let all: Vec<_> = calls.iter().map(|&c| (c, 0..1)).collect();
                // Each view of the mask rasterizes every call.
                view(&fbs[0], render_pass, first_view, &all, &SKY_ONCE) * faces.count_ones() as u64
            }
            // One instance per face an object meets (gl_InstanceIndex is the
            // face): a draw per run of consecutive faces.
            (Strategy::Layered, _) => {
                let runs: Vec<_> = calls
                    .iter()
                    .flat_map(|&c| face_runs(c.faces).into_iter().map(move |r| (c, r)))
                    .collect();
                view(&fbs[0], render_pass, first_view, &runs, &face_runs(faces))
            }
            (Strategy::PerFace, None) => panic!("a per-face probe pass names its face"),
        }
    }

    /// Lookup "hybrid" (`Op::Distance`): faces `faces` just rendered into
    /// `cube` at `level`, their depth into the distance pyramid's base.
    pub fn record_distances(
        &self,
        cmd: &Cmd<'_>,
        (cube, faces, level): (usize, u8, u32),
        depth: DepthRange,
        one_face_depth: bool,
    ) {
        let Some((array, d)) = self.array.as_ref().and_then(|a| Some((a, a.distances.as_ref()?))) else {
            return;
        };
        let layer: fn(usize) -> u32 = if one_face_depth { |_| 0 } else { |f| f as u32 };
        d.convert(cmd, &array.depth, layer, (cube as u32, faces, level), depth);
    }

    /// Lookup "hybrid" (`Op::Pyramid`): the pyramid levels above `level` of `cube`.
    pub fn record_pyramid(&self, cmd: &Cmd<'_>, cube: usize, level: u32) {
        if let Some(d) = self.array.as_ref().and_then(|a| a.distances.as_ref()) {
            d.build_pyramid(cmd, cube as u32, level);
        }
    }

    /// Lookup "hybrid": the distances of probe `index` in `slot` at mip
    /// `level`, minima or (`max`) maxima (six faces, rows from the first),
    /// None without pyramids.
    pub fn read_distances(
        &self,
        (index, slot): (usize, usize),
        level: u32,
        max: bool,
    ) -> Result<Option<Vec<Vec<f32>>>> {
        let Some(d) = self.array.as_ref().and_then(|a| a.distances.as_ref()) else {
            return Ok(None);
        };
        let cube = self.layout.index(slot, index) as u32;
        d.read_back(cube, level, max).map(Some)
    }

    /// Reads mip `level` of slot `slot` of probe `index` back: six faces of RGBA f32, rows from
    /// the face image's first row, as `texture(samplerCube, dir)` sees them.
    /// Waits for the GPU: a measurement and test path, not a fast one.
    pub fn read_back(&self, index: usize, slot: usize, level: u32) -> Result<Vec<Vec<f32>>> {
        let Some(array) = &self.array else {
            return Ok(Vec::new());
        };
        let side = level_size(self.size, level);
        let texels = (side * side) as usize;
        let first = self.first_layer(slot, index);
        let bytes = array.image.read_layers(first..first + 6, level, SHADER_READ)?;
        let halves: Vec<u16> = bytemuck::pod_collect_to_vec(&bytes);
        let floats: Vec<f32> = halves.iter().map(|&h| half_to_f32(h)).collect();
        Ok(floats.chunks_exact(texels * 4).map(<[f32]>::to_vec).collect())
    }
}

/// The runs of consecutive set bits of a face mask, as instance ranges.
pub fn face_runs(mask: u8) -> Vec<Range<u32>> {
    let mut runs = Vec::new();
    let mut f = 0;
    while f < 6 {
        if mask & (1 << f) != 0 {
            let start = f;
            while f < 6 && mask & (1 << f) != 0 {
                f += 1;
            }
            runs.push(start..f);
        } else {
            f += 1;
        }
    }
    runs
}

impl ProbeArray {
    fn new(
        device: &Arc<Device>,
        strategy: Strategy,
        render_pass: &RenderPass,
        (size, levels): (u32, u32),
        names: &[String],
        layout: ProbeLayout,
        hybrid: bool,
    ) -> Result<ProbeArray> {
        let depth_layers = depth_layers(strategy);
        // Mip 0's size: every level's framebuffer fits in it. Hybrid reads it
        // after each pass into the distance pyramids.
        let sampled = if hybrid {
            vk::ImageUsageFlags::SAMPLED
        } else {
            vk::ImageUsageFlags::empty()
        };
        let mut depth = Image::new(
            device,
            "probe depth (shared by every probe)",
            ImageDesc {
                layers: depth_layers,
                ..ImageDesc::d2(DEPTH_FORMAT, size, size).usage(vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | sampled)
            },
        )?;
        let depth_view = if depth_layers == 1 {
            depth.view("probe depth", vk::ImageViewType::TYPE_2D, 0, 1)?
        } else {
            depth.view("probe depth layers", vk::ImageViewType::TYPE_2D_ARRAY, 0, 6)?
        };
        let mut image = Image::new(
            device,
            "probes (cube array)",
            ImageDesc {
                layers: layout.cube_layers(),
                ..ImageDesc::cube(PROBE_FORMAT, size).mips(levels).usage(
                    vk::ImageUsageFlags::COLOR_ATTACHMENT
                        | vk::ImageUsageFlags::SAMPLED
                        | vk::ImageUsageFlags::TRANSFER_SRC
                        | vk::ImageUsageFlags::TRANSFER_DST,
                )
            },
        )?;
        let slot_views = slot_views(&mut image, layout, SlotView::Cubes, "probes (cube array)")?;
        // Every layer starts black and ready for sampling: a view of a slot is
        // sampled whole, including cubes no round has written yet.
        clear_for_sampling(device, &image, "clear probes")?;
        let distances = if hybrid {
            let read = depth.view(
                "probe depth (sampled)",
                vk::ImageViewType::TYPE_2D_ARRAY,
                0,
                depth_layers,
            )?;
            Some(DistancePyramid::new(device, size, layout.count() as u32, read)?)
        } else {
            None
        };
        let mut array = ProbeArray {
            layout,
            image,
            depth_view,
            distances,
            slot_views,
            framebuffers: HashMap::new(),
            face_views: HashMap::new(),
            depth,
        };
        let level0 = array.attachments(device, strategy, render_pass, (size, 0, ALL_FACES), names)?;
        array.framebuffers.insert((ALL_FACES, 0), level0);
        Ok(array)
    }
}

impl ProbeArray {
    /// The framebuffers of (`key` mask, mip `level`) for every (slot, probe)
    /// cube, made with `render_pass`: per-face, one per face; otherwise one
    /// over the cube's six faces (their view made once per level).
    fn attachments(
        &mut self,
        device: &Arc<Device>,
        strategy: Strategy,
        render_pass: &RenderPass,
        (size, level, key): (u32, u32, u8),
        names: &[String],
    ) -> Result<Vec<Vec<Framebuffer>>> {
        let layout = self.layout;
        let side = level_size(size, level);
        let extent = vk::Extent2D {
            width: side,
            height: side,
        };
        let levels = level..level + 1;
        if strategy != Strategy::PerFace && !self.face_views.contains_key(&level) {
            let views = (0..layout.count())
                .map(|cube| {
                    let (slot, probe) = layout.slot_and_probe(cube);
                    let first = first_layer(cube);
                    self.image.view_levels(
                        &format!("probe {} slot {slot} level {level} faces", names[probe]),
                        vk::ImageViewType::TYPE_2D_ARRAY,
                        first..first + 6,
                        levels.clone(),
                    )
                })
                .collect::<Result<Vec<_>>>()?;
            self.face_views.insert(level, views);
        }
        let mut framebuffers = Vec::with_capacity(layout.count());
        for cube in 0..layout.count() {
            let (slot, probe) = layout.slot_and_probe(cube);
            let label = match key {
                ALL_FACES => format!("probe {} slot {slot} level {level}", names[probe]),
                _ => format!("probe cube {cube} faces {key:06b} level {level}"),
            };
            let mut fbs = Vec::new();
            if strategy == Strategy::PerFace {
                for face in CubeFace::ALL {
                    let face_label = format!("{label} face {}", face.label());
                    let layer = first_layer(cube) + face.layer();
                    let view = self.image.view_levels(
                        &face_label,
                        vk::ImageViewType::TYPE_2D,
                        layer..layer + 1,
                        levels.clone(),
                    )?;
                    let attachments = [view, self.depth_view];
                    fbs.push(Framebuffer::new(
                        device,
                        &face_label,
                        render_pass,
                        &attachments,
                        extent,
                        1,
                    )?);
                }
            } else {
                let attachments = [self.face_views[&level][cube], self.depth_view];
                let layers = if strategy == Strategy::Layered { 6 } else { 1 };
                fbs.push(Framebuffer::new(
                    device,
                    &label,
                    render_pass,
                    &attachments,
                    extent,
                    layers,
                )?);
            }
            framebuffers.push(fbs);
        }
        Ok(framebuffers)
    }
}

/// IEEE binary16 to f32.
pub fn half_to_f32(h: u16) -> f32 {
    let sign = ((h >> 15) as u32) << 31;
    let exp = ((h >> 10) & 0x1f) as u32;
    let mant = (h & 0x3ff) as u32;
    let bits = match (exp, mant) {
        (0, 0) => sign,
        (0, m) => {
            // Subnormal: renormalise.
            let shift = m.leading_zeros() - 21;
            sign | ((127 - 15 + 1 - shift) << 23) | ((m << shift) & 0x3ff) << 13
        }
        (0x1f, m) => sign | 0x7f80_0000 | (m << 13),
        (e, m) => sign | ((e + 127 - 15) << 23) | (m << 13),
    };
    f32::from_bits(bits)
}

#[cfg(test)]
mod tests {
    use super::{face_runs, half_to_f32};

    #[test]
    fn halves_decode() {
        assert_eq!(half_to_f32(0x3c00), 1.0);
        assert_eq!(half_to_f32(0xc000), -2.0);
        assert_eq!(half_to_f32(0x3555), 0.333_251_95);
        assert_eq!(half_to_f32(0x0001), 5.960_464_5e-8);
        assert_eq!(half_to_f32(0x7bff), 65504.0);
        assert!(half_to_f32(0x7c00).is_infinite());
        assert!(half_to_f32(0x7e00).is_nan());
    }

    #[test]
    fn face_masks_become_instance_runs() {
        assert_eq!(face_runs(0b11_1111), vec![0..6]);
        assert_eq!(face_runs(0), Vec::<std::ops::Range<u32>>::new());
        assert_eq!(face_runs(0b10_0101), vec![0..1, 2..3, 5..6]);
        assert_eq!(face_runs(0b01_1110), vec![1..5]);
    }
}
