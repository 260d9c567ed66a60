//! Planar probes: a flat mirror's reflection rendered once from the main
//! camera mirrored in the mirror's plane, with an oblique near plane on the
//! mirror so nothing behind it is drawn. The main view samples it in screen
//! space (the mirror pixel's own position, exact); any other view (a probe
//! face or another planar probe seeing the mirror) marches its reflected ray
//! through the image against the distances stored in its alpha, as the
//! distance lookup does in a cube (glsl/include/mesh_fragment.glsl).
//!
//! The cameras are planned in `plan::mirror`; `PlanarTargets` holds the images: one 2D
//! array of `slots x planar probes` layers at the size `planar_scale` gives,
//! each slot one view, one shared depth image.

use super::images::{clear_for_sampling, slot_views, SlotView};
use super::probe::{half_to_f32, DEPTH_FORMAT, PROBE_FORMAT};
use super::view::{record_view, ViewInputs, ViewTarget, SKY_ONCE};
use crate::error::Result;
use crate::gpu_scene::texture::{upload_textures, Upload};
use crate::render::frame::data::DrawCall;
use crate::render::frame::layout::ProbeLayout;
use crate::vk::image::SHADER_READ;
use crate::vk::pipeline::{Framebuffer, RenderPass};
use crate::vk::{Cmd, Device, Image, ImageDesc, Sampler, Texture};
use ash::vk;
use std::sync::Arc;

pub struct PlanarTargets {
    /// The image size every planar probe has.
    pub width: u32,
    pub height: u32,
    pub count: usize,
    pub slots: usize,
    pub render_pass: RenderPass,
    images: Option<PlanarImages>,
    /// A black 1x1 2D array bound where there is no planar probe.
    placeholder: (Texture, vk::ImageView),
    /// Bilinear, clamped at the edges.
    pub sampler: Sampler,
}

struct PlanarImages {
    /// Every (slot, planar probe)'s image, at its `ProbeLayout` index.
    color: Image,
    _depth: Image,
    /// Per slot, the 2D-array view of every planar probe's image in it.
    slot_views: Vec<vk::ImageView>,
    /// Per (slot, planar probe).
    framebuffers: Vec<Framebuffer>,
}

impl PlanarTargets {
    /// `names`: one per planar probe, each with `slots` images of `extent`.
    pub fn new(device: &Arc<Device>, extent: (u32, u32), names: &[String], slots: usize) -> Result<PlanarTargets> {
        let render_pass = RenderPass::new(
            device,
            "planar probe pass",
            (PROBE_FORMAT, DEPTH_FORMAT),
            (vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL, false),
            0,
        )?;
        let black = [0u8, 0, 0, 255];
        let mut t = upload_textures(device, &[Upload::solid("no planar probes", &black, 1)])?
            .pop()
            .expect("one texture per upload");
        let view = t
            .image
            .view("no planar probes", vk::ImageViewType::TYPE_2D_ARRAY, 0, 1)?;
        let (width, height) = extent;
        let images = if names.is_empty() {
            None
        } else {
            Some(PlanarImages::new(device, &render_pass, extent, names, slots)?)
        };
        Ok(PlanarTargets {
            width,
            height,
            count: names.len(),
            slots,
            render_pass,
            images,
            placeholder: (t, view),
            sampler: Sampler::new(device, "planar probes", vk::SamplerAddressMode::CLAMP_TO_EDGE, false)?,
        })
    }

    /// Reads slot `slot` of planar probe `planar` (its index among the
    /// planar probes) back: RGBA f32, rows top to bottom as the main view's
    /// pixels. Waits for the GPU: a measurement and test path.
    pub fn read_back(&self, planar: usize, slot: usize) -> Result<Vec<f32>> {
        let Some(images) = &self.images else {
            return Ok(Vec::new());
        };
        let layer = ProbeLayout::new(self.count, self.slots).index(slot, planar) as u32;
        let bytes = images.color.read_layers(layer..layer + 1, 0, SHADER_READ)?;
        let halves: Vec<u16> = bytemuck::pod_collect_to_vec(&bytes);
        Ok(halves.iter().map(|&h| half_to_f32(h)).collect())
    }

    /// The 2D-array view of `slot` (every planar probe's image, in planar
    /// order); None: the placeholder.
    pub fn slot_view(&self, slot: Option<usize>) -> vk::ImageView {
        match (&self.images, slot) {
            (Some(i), Some(s)) => i.slot_views[s],
            _ => self.placeholder.1,
        }
    }

    /// Records a planar probe pass (`Op::Planar`) into image `layer` (its
    /// index in the planar `ProbeLayout`), from view `view` with `calls`
    /// (only the `footprint` texels when given), labelled `name`.
    pub fn record(
        &self,
        cmd: &Cmd<'_>,
        (layer, view, footprint): (usize, u32, Option<[u32; 4]>),
        calls: &[DrawCall],
        inputs: &ViewInputs<'_>,
        name: &str,
    ) -> u64 {
        let Some(images) = &self.images else { return 0 };
        let target = ViewTarget {
            name,
            render_pass: &self.render_pass,
            framebuffer: &images.framebuffers[layer],
            // Rows top to bottom like the main pass: texel (x, y) is pixel (x, y).
            flip_y: true,
            area: footprint.map(|[x0, y0, x1, y1]| vk::Rect2D {
                offset: vk::Offset2D {
                    x: x0 as i32,
                    y: y0 as i32,
                },
                extent: vk::Extent2D {
                    width: x1 - x0,
                    height: y1 - y0,
                },
            }),
        };
        let calls: Vec<_> = calls.iter().map(|&c| (c, 0..1)).collect();
        record_view(cmd, &target, inputs, view, &calls, &SKY_ONCE)
    }
}

impl PlanarImages {
    fn new(
        device: &Arc<Device>,
        render_pass: &RenderPass,
        (width, height): (u32, u32),
        names: &[String],
        slots: usize,
    ) -> Result<PlanarImages> {
        let layout = ProbeLayout::new(names.len(), slots);
        let mut color = Image::new(
            device,
            "planar probes (2D array)",
            ImageDesc {
                layers: layout.count() as u32,
                ..ImageDesc::d2(PROBE_FORMAT, width, height).usage(
                    vk::ImageUsageFlags::COLOR_ATTACHMENT
                        | vk::ImageUsageFlags::SAMPLED
                        | vk::ImageUsageFlags::TRANSFER_SRC
                        | vk::ImageUsageFlags::TRANSFER_DST,
                )
            },
        )?;
        let mut depth = Image::new(
            device,
            "planar probe depth",
            ImageDesc::d2(DEPTH_FORMAT, width, height).usage(vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT),
        )?;
        let depth_view = depth.view("planar probe depth", vk::ImageViewType::TYPE_2D, 0, 1)?;
        let slot_views = slot_views(&mut color, layout, SlotView::Layers, "planar probes")?;
        let mut framebuffers = Vec::with_capacity(layout.count());
        for layer in 0..layout.count() {
            let (slot, probe) = layout.slot_and_probe(layer);
            let label = format!("planar probe {} slot {slot}", names[probe]);
            let view = color.view(&label, vk::ImageViewType::TYPE_2D, layer as u32, 1)?;
            framebuffers.push(Framebuffer::new(
                device,
                &label,
                render_pass,
                &[view, depth_view],
                vk::Extent2D { width, height },
                1,
            )?);
        }
        // Every layer starts black and ready for sampling, like the cubes.
        clear_for_sampling(device, &color, "clear planar probes")?;
        Ok(PlanarImages {
            color,
            _depth: depth,
            slot_views,
            framebuffers,
        })
    }
}
