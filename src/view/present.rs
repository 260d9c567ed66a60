//! The viewer's present pass: the main pass's supersampled colour averaged
//! down into a swapchain image, the overlay drawn over it, sRGB encoded; and,
//! when asked, the finished image copied back for a screenshot.

use super::text::OverlayText;
use crate::error::Result;
use crate::render::FRAMES_IN_FLIGHT;
use crate::scene::{Display, ToneMap};
use crate::vk::pipeline::{Framebuffer, GraphicsDesc, Pipeline, PipelineLayout, RenderPass, ShaderModule};
use crate::vk::swapchain::Swapchain;
use crate::vk::{Binding, Buffer, Cmd, DescriptorPool, DescriptorSetLayout, Device, Sampler, SetWriter};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// The overlay's grid is cut to this many columns and rows.
pub const MAX_COLS: u32 = 160;
pub const MAX_ROWS: u32 = 32;

/// `glsl/present.frag`'s push constants.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    ssaa: u32,
    encode_srgb: u32,
    show_overlay: u32,
    /// 0: clamp, 1: ACES (`scene::ToneMap`).
    tonemap: u32,
    /// 2^exposure.
    scale: f32,
    pad: [u32; 3],
}
const _: () = assert!(size_of::<Push>() == 32);

/// One frame slot's own buffers: the overlay block and the screenshot copy.
struct Slot {
    set: vk::DescriptorSet,
    overlay: Buffer,
    /// Sized to the swapchain; made when a screenshot is first asked for.
    readback: Option<Buffer>,
}

pub struct PresentPass {
    device: Arc<Device>,
    framebuffers: Vec<Framebuffer>,
    pipeline: Pipeline,
    render_pass: RenderPass,
    layout: PipelineLayout,
    slots: Vec<Slot>,
    _pool: DescriptorPool,
    _set_layout: DescriptorSetLayout,
    sampler: Sampler,
    pub format: vk::Format,
}

impl PresentPass {
    /// The pass, pipeline and per-slot sets for swapchain images of `format`.
    pub fn new(device: &Arc<Device>, format: vk::Format) -> Result<PresentPass> {
        let fs = vk::ShaderStageFlags::FRAGMENT;
        let set_layout = DescriptorSetLayout::new(
            device,
            "present set",
            &[
                Binding::new(0, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, 1, fs),
                Binding::new(1, vk::DescriptorType::STORAGE_BUFFER, 1, fs),
            ],
        )?;
        let layout =
            PipelineLayout::with_push_stages(device, "present layout", &[&set_layout], size_of::<Push>() as u32, fs)?;
        let render_pass = RenderPass::present(device, "present pass", format)?;
        let vertex = ShaderModule::new(device, "present.vert")?;
        let fragment = ShaderModule::new(device, "present.frag")?;
        let pipeline = Pipeline::graphics(
            device,
            &GraphicsDesc {
                name: "present",
                vertex: &vertex,
                fragment: &fragment,
                vertex_stride: 0,
                attributes: &[],
                depth_test: false,
                cull: vk::CullModeFlags::NONE,
                front_face: vk::FrontFace::COUNTER_CLOCKWISE,
            },
            &layout,
            &render_pass,
        )?;
        let (pool, mut sets) =
            DescriptorPool::with_sets(device, "present sets", &[(&set_layout, FRAMES_IN_FLIGHT as u32)])?;
        let bytes = (OverlayText::words_for(MAX_COLS, MAX_ROWS) * 4) as u64;
        let slots = sets
            .remove(0)
            .into_iter()
            .enumerate()
            .map(|(i, set)| {
                device.set_name(set, &format!("present set {i}"));
                let overlay = Buffer::new(
                    device,
                    &format!("overlay text {i}"),
                    bytes,
                    vk::BufferUsageFlags::STORAGE_BUFFER,
                    MemoryLocation::CpuToGpu,
                )?;
                Ok(Slot {
                    set,
                    overlay,
                    readback: None,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(PresentPass {
            device: device.clone(),
            framebuffers: Vec::new(),
            pipeline,
            render_pass,
            layout,
            slots,
            _pool: pool,
            _set_layout: set_layout,
            sampler: Sampler::nearest(device, "present sampler")?,
            format,
        })
    }

    /// Framebuffers for each image of a new swapchain; drops the screenshot
    /// buffers sized for the old one. No frame may be in flight.
    pub fn set_swapchain(&mut self, swapchain: &Swapchain) -> Result<()> {
        self.framebuffers = swapchain
            .views
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                Framebuffer::new(
                    &self.device,
                    &format!("swapchain framebuffer {i}"),
                    &self.render_pass,
                    &[v],
                    swapchain.extent,
                    1,
                )
            })
            .collect::<Result<_>>()?;
        for s in &mut self.slots {
            s.readback = None;
        }
        Ok(())
    }

    /// Points every slot at a new main colour image. No frame may be in flight.
    pub fn set_source(&mut self, color: vk::ImageView) {
        for s in &self.slots {
            SetWriter::new(s.set)
                .images(0, &[(color, &self.sampler)])
                .buffer(1, vk::DescriptorType::STORAGE_BUFFER, &s.overlay)
                .write(&self.device);
        }
    }

    /// Records the pass into swapchain image `image` for slot `slot` (whose
    /// last use the caller has waited for), with `overlay` drawn unless None,
    /// and the screenshot copy when `screenshot`.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &mut self,
        cmd: &Cmd<'_>,
        slot: usize,
        swapchain: &Swapchain,
        image: u32,
        ssaa: u32,
        display: &Display,
        overlay: Option<&OverlayText>,
        screenshot: bool,
    ) -> Result<()> {
        let s = &mut self.slots[slot];
        if let Some(text) = overlay {
            let mut text = text.clone();
            text.lines.truncate(MAX_ROWS as usize);
            for l in &mut text.lines {
                if l.chars().count() > MAX_COLS as usize {
                    *l = l.chars().take(MAX_COLS as usize).collect();
                }
            }
            // The slot's last frame has finished: the GPU reads none of it.
            s.overlay.write(0, bytemuck::cast_slice(&text.words()));
        }
        let push = Push {
            ssaa,
            encode_srgb: swapchain.encode_srgb as u32,
            show_overlay: overlay.is_some() as u32,
            tonemap: match display.tonemap {
                ToneMap::Clamp => 0,
                ToneMap::Aces => 1,
            },
            scale: display.exposure.exp2() as f32,
            pad: [0; 3],
        };
        cmd.begin_label("present");
        cmd.begin_render_pass(&self.render_pass, &self.framebuffers[image as usize], &[], false);
        cmd.bind_pipeline(vk::PipelineBindPoint::GRAPHICS, &self.pipeline);
        cmd.bind_sets(vk::PipelineBindPoint::GRAPHICS, &self.layout, 0, &[s.set], &[]);
        cmd.push_constants(&self.layout, vk::ShaderStageFlags::FRAGMENT, bytemuck::bytes_of(&push));
        cmd.draw(3, 0..1);
        cmd.end_render_pass();
        if screenshot {
            let e = swapchain.extent;
            if s.readback.is_none() {
                s.readback = Some(Buffer::new(
                    &self.device,
                    &format!("screenshot {slot}"),
                    e.width as u64 * e.height as u64 * 4,
                    vk::BufferUsageFlags::TRANSFER_DST,
                    MemoryLocation::GpuToCpu,
                )?);
            }
            if let Some(b) = &s.readback {
                swapchain.record_readback(cmd, image, b);
            }
        }
        cmd.end_label();
        Ok(())
    }

    /// Slot `slot`'s screenshot as RGB rows, top to bottom, once the frame
    /// that copied it has finished.
    pub fn screenshot(&self, slot: usize, swapchain: &Swapchain) -> Option<image::RgbImage> {
        let b = self.slots[slot].readback.as_ref()?;
        let e = swapchain.extent;
        let bytes = &b.mapped()[..(e.width * e.height * 4) as usize];
        let rgb = bytes.chunks_exact(4).flat_map(|p| swapchain.to_rgb(p)).collect();
        image::RgbImage::from_raw(e.width, e.height, rgb)
    }
}
