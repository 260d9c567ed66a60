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
use super::frame_data::DrawCall;
use super::layout::{first_layer, ProbeLayout};
use super::pass::{record_view, ViewInputs, ViewTarget, SKY_ONCE};
use super::plan::{ProbeRender, ALL_FACES};
use super::timing::{PassKind, Stamper};
use crate::error::Result;
use crate::gpu_scene::camera::{CubeFace, DepthRange};
use crate::gpu_scene::texture::{upload_textures, Upload};
use crate::scene::Strategy;
use crate::vk::image::{SHADER_READ, TRANSFER_DST, UNDEFINED};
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
    narrowed: HashMap<u8, NarrowedPass>,
    /// Test only: leave out the barrier between a per-face conversion and the
    /// next face's pass, so that a test can show hazard tracking catches it.
    pub drop_distance_barrier: bool,
}

/// A multiview render pass over some faces, and per mip level its
/// framebuffer per cube.
pub struct NarrowedPass {
    pub render_pass: RenderPass,
    framebuffers: HashMap<u32, Vec<Framebuffer>>,
}

struct ProbeArray {
    layout: ProbeLayout,
    image: Image,
    depth_view: vk::ImageView,
    /// Lookup "hybrid": every cube's distance pyramids.
    distances: Option<DistancePyramid>,
    /// Per slot, the cube-array view of every probe's cube in it.
    slot_views: Vec<vk::ImageView>,
    /// The attachments of each mip level a frame has rendered into (level 0
    /// made with the array, the others when a frame first needs them).
    levels: HashMap<u32, LevelTargets>,
    depth: Image,
}

/// The attachments of one mip level of the probe array.
struct LevelTargets {
    /// Single-pass strategies: per (slot, probe), the 2D-array view of its six faces.
    cube_views: Vec<vk::ImageView>,
    /// Per (slot, probe): per-face, one framebuffer per face (+X..-Z);
    /// single-pass strategies, one.
    framebuffers: Vec<Vec<Framebuffer>>,
}

/// The face size of mip `level` of a `size` cube.
pub fn level_size(size: u32, level: u32) -> u32 {
    (size >> level).max(1)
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
        let render_pass = RenderPass::new(
            device,
            &format!("probe pass ({})", strategy.name()),
            PROBE_FORMAT,
            DEPTH_FORMAT,
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            view_mask,
        )?;
        let keeping = if strategy == Strategy::Layered {
            Some(RenderPass::keeping_color(
                device,
                "probe pass (layered, some faces)",
                (PROBE_FORMAT, DEPTH_FORMAT),
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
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
            drop_distance_barrier: false,
        })
    }

    /// Makes the attachments of mip `level` and, multiview, the pass over the
    /// faces in `mask` with its framebuffers at that level, unless they exist.
    pub fn ensure(&mut self, device: &Arc<Device>, mask: u8, level: u32) -> Result<()> {
        let Some(array) = &mut self.array else { return Ok(()) };
        let (strategy, size) = (self.strategy, self.size);
        if !array.levels.contains_key(&level) {
            let targets = LevelTargets::new(array, device, strategy, &self.render_pass, (size, level), &self.names)?;
            array.levels.insert(level, targets);
        }
        if strategy != Strategy::Multiview || mask == ALL_FACES {
            return Ok(());
        }
        let narrowed = match self.narrowed.entry(mask) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => e.insert(NarrowedPass {
                render_pass: RenderPass::new(
                    device,
                    &format!("probe pass (multiview {mask:06b})"),
                    PROBE_FORMAT,
                    DEPTH_FORMAT,
                    vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    mask as u32,
                )?,
                framebuffers: HashMap::new(),
            }),
        };
        if !narrowed.framebuffers.contains_key(&level) {
            let side = level_size(size, level);
            let extent = vk::Extent2D {
                width: side,
                height: side,
            };
            let framebuffers = array.levels[&level]
                .cube_views
                .iter()
                .enumerate()
                .map(|(cube, view)| {
                    let label = format!("probe cube {cube} faces {mask:06b} level {level}");
                    Framebuffer::new(
                        device,
                        &label,
                        &narrowed.render_pass,
                        &[*view, array.depth_view],
                        extent,
                        1,
                    )
                })
                .collect::<Result<Vec<_>>>()?;
            narrowed.framebuffers.insert(level, framebuffers);
        }
        Ok(())
    }

    /// The multiview pass over the faces in `mask`, once `ensure` made it.
    pub fn narrowed_pass(&self, mask: u8) -> Option<&RenderPass> {
        self.narrowed.get(&mask).map(|n| &n.render_pass)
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

    /// Records the six faces of `render.probe` in `round` into `write_slot`:
    /// views `first_view`..+6 (+X..-Z), each face drawing the calls that meet
    /// it, each pass timed and labelled "probe NAME round K face +X" (or
    /// "probe NAME round K (multiview)").
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        cmd: &Cmd<'_>,
        render: &ProbeRender,
        (round, write_slot, level, depth): (u32, usize, u32, DepthRange),
        first_view: u32,
        calls: &[DrawCall],
        inputs: &ViewInputs<'_>,
        stamper: &Stamper<'_>,
    ) {
        let Some(array) = &self.array else { return };
        let name = &self.names[render.probe];
        let Some(targets) = array.levels.get(&level) else {
            panic!("probe level {level} recorded before `ensure` made it");
        };
        let cube = self.layout.index(write_slot, render.probe);
        let fbs = &targets.framebuffers[cube];
        // Lookup "hybrid": the faces just rendered into the distance pyramids.
        let distances = |faces: u8, depth_layer: fn(usize) -> u32| {
            if let Some(d) = &array.distances {
                d.convert(cmd, &array.depth, depth_layer, (cube as u32, faces, level), depth);
            }
        };
        // A layered pass over some faces keeps the others (its sky covers
        // every texel of the faces it draws, so nothing needs clearing).
        let pass = match &self.keeping {
            Some(keeping) if render.faces != ALL_FACES => keeping,
            _ => &self.render_pass,
        };
        let view = |label: &str, fb: &Framebuffer, first: u32, calls: &[(DrawCall, Range<u32>)], sky: &[Range<u32>]| {
            let target = ViewTarget {
                name: label,
                render_pass: pass,
                framebuffer: fb,
                flip_y: false,
                area: None,
            };
            let start = stamper.last();
            record_view(cmd, &target, inputs, first, calls, sky);
            let kind = if self.strategy == Strategy::PerFace {
                PassKind::Face
            } else {
                PassKind::Probe
            };
            stamper.pass(cmd, label.to_string(), kind, start);
        };
        match self.strategy {
            Strategy::PerFace => {
                // Faces nothing samples are not rendered: they keep what they hold.
                for (f, fb) in fbs.iter().enumerate().filter(|(f, _)| render.faces & (1 << f) != 0) {
                    let face: Vec<_> = calls
                        .iter()
                        .filter(|c| c.faces & (1 << f) != 0)
                        .map(|&c| (c, 0..1))
                        .collect();
                    let label = format!("probe {name} round {round} face {}", CubeFace::ALL[f].label());
                    view(&label, fb, first_view + f as u32, &face, &SKY_ONCE);
                    // The next face's pass reuses the depth image.
                    distances(1 << f, |_| 0);
                    if let (Some(d), false) = (&array.distances, self.drop_distance_barrier) {
                        d.before_next_face(cmd);
                    }
                }
            }
            // The vertex shader adds the face to the view index (gl_ViewIndex,
            // the face's bit in the view mask); every face of the pass sees the
            // union of the calls. A probe needing fewer faces uses the pass
            // whose view mask holds just those (`inputs` carries its pipelines).
            Strategy::Multiview => {
                let all: Vec<_> = calls.iter().map(|&c| (c, 0..1)).collect();
                let label = format!("probe {name} round {round} (multiview)");
                let narrowed = self
                    .narrowed
                    .get(&render.faces)
                    .and_then(|n| Some((&n.render_pass, n.framebuffers.get(&level)?)));
                match narrowed {
                    Some((render_pass, framebuffers)) if render.faces != ALL_FACES => {
                        let start = stamper.last();
                        let target = ViewTarget {
                            name: &label,
                            render_pass,
                            framebuffer: &framebuffers[cube],
                            flip_y: false,
                            area: None,
                        };
                        record_view(cmd, &target, inputs, first_view, &all, &SKY_ONCE);
                        stamper.pass(cmd, label.clone(), PassKind::Probe, start);
                    }
                    _ => view(&label, &fbs[0], first_view, &all, &SKY_ONCE),
                }
                distances(render.faces, |f| f as u32);
            }
            // One instance per face an object meets (gl_InstanceIndex is the
            // face): a draw per run of consecutive faces.
            Strategy::Layered => {
                let runs: Vec<_> = calls
                    .iter()
                    .flat_map(|&c| face_runs(c.faces).into_iter().map(move |r| (c, r)))
                    .collect();
                view(
                    &format!("probe {name} round {round} (layered)"),
                    &fbs[0],
                    first_view,
                    &runs,
                    &face_runs(render.faces),
                );
                distances(render.faces, |f| f as u32);
            }
        }
        if let Some(d) = &array.distances {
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

/// Clears every layer and level of `image` to transparent black and leaves it
/// ready for sampling (waits for the GPU: a creation step).
pub fn clear_for_sampling(device: &Device, image: &Image, label: &str) -> Result<()> {
    device.submit_and_wait(label, |cmd| {
        let all = image.all();
        cmd.image_barrier(image, all, UNDEFINED, TRANSFER_DST);
        cmd.clear_color_image(image, all, [0.0, 0.0, 0.0, 0.0]);
        cmd.image_barrier(image, all, TRANSFER_DST, SHADER_READ);
        Ok(())
    })
}

/// Clears every layer and level of `image` to `color` and leaves it in
/// GENERAL for good, for compute shaders to write and fragment and compute
/// shaders to read (waits for the GPU: a creation step).
pub fn clear_to_general(device: &Device, image: &Image, label: &str, color: [f32; 4]) -> Result<()> {
    device.submit_and_wait(label, |cmd| {
        let all = image.all();
        let general = (
            vk::ImageLayout::GENERAL,
            vk::PipelineStageFlags::TRANSFER,
            vk::AccessFlags::TRANSFER_WRITE,
        );
        cmd.image_barrier(image, all, UNDEFINED, general);
        cmd.clear_color_image_in(image, all, color, vk::ImageLayout::GENERAL);
        cmd.memory_barrier(
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE),
            (
                vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::FRAGMENT_SHADER,
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
            ),
        );
        Ok(())
    })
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
        let slot_views = (0..layout.slots)
            .map(|s| {
                let layers = layout.slot_cube_layers(s);
                image.view(
                    &format!("probes slot {s} (cube array)"),
                    vk::ImageViewType::CUBE_ARRAY,
                    layers.start,
                    layers.len() as u32,
                )
            })
            .collect::<Result<Vec<_>>>()?;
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
            levels: HashMap::new(),
            depth,
        };
        let level0 = LevelTargets::new(&mut array, device, strategy, render_pass, (size, 0), names)?;
        array.levels.insert(0, level0);
        Ok(array)
    }
}

impl LevelTargets {
    /// Views and framebuffers of mip `level` for every (slot, probe) cube.
    fn new(
        array: &mut ProbeArray,
        device: &Arc<Device>,
        strategy: Strategy,
        render_pass: &RenderPass,
        (size, level): (u32, u32),
        names: &[String],
    ) -> Result<LevelTargets> {
        let layout = array.layout;
        let side = level_size(size, level);
        let extent = vk::Extent2D {
            width: side,
            height: side,
        };
        let levels = level..level + 1;
        let mut framebuffers = Vec::with_capacity(layout.count());
        let mut cube_views = Vec::new();
        for cube in 0..layout.count() {
            let (slot, probe) = layout.slot_and_probe(cube);
            let label = format!("probe {} slot {slot} level {level}", names[probe]);
            let first = first_layer(cube);
            let mut fbs = Vec::new();
            match strategy {
                Strategy::PerFace => {
                    for face in CubeFace::ALL {
                        let face_label = format!("{label} face {}", face.label());
                        let layer = first + face.layer();
                        let view = array.image.view_levels(
                            &face_label,
                            vk::ImageViewType::TYPE_2D,
                            layer..layer + 1,
                            levels.clone(),
                        )?;
                        fbs.push(Framebuffer::new(
                            device,
                            &face_label,
                            render_pass,
                            &[view, array.depth_view],
                            extent,
                            1,
                        )?);
                    }
                }
                Strategy::Multiview | Strategy::Layered => {
                    let view = array.image.view_levels(
                        &format!("{label} faces"),
                        vk::ImageViewType::TYPE_2D_ARRAY,
                        first..first + 6,
                        levels.clone(),
                    )?;
                    cube_views.push(view);
                    let layers = if strategy == Strategy::Layered { 6 } else { 1 };
                    fbs.push(Framebuffer::new(
                        device,
                        &label,
                        render_pass,
                        &[view, array.depth_view],
                        extent,
                        layers,
                    )?);
                }
            }
            framebuffers.push(fbs);
        }
        Ok(LevelTargets {
            cube_views,
            framebuffers,
        })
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
