//! The main camera pass: the scene drawn from the eye into an RGBA32F image
//! at the supersampled size, then copied to a host buffer (one per frame in
//! flight, so the host reads one frame while the next renders).

use super::probe::DEPTH_FORMAT;
use super::view::{record_view, ViewInputs, ViewTarget, SKY_ONCE};
use crate::error::Result;
use crate::gpu_scene::view::MAIN_VIEW;
use crate::render::frame::data::FrameData;
use crate::vk::image::texel_bytes;
use crate::vk::pipeline::{Framebuffer, RenderPass};
use crate::vk::{Buffer, Cmd, Device, Image, ImageDesc};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub const MAIN_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

pub struct MainTarget {
    pub width: u32,
    pub height: u32,
    pub render_pass: RenderPass,
    /// The colour is sampled by a later pass (the viewer's present pass) in
    /// SHADER_READ_ONLY_OPTIMAL instead of copied to the host.
    pub sampled: bool,
    /// The colour image's view, for a pass that samples it.
    pub color_view: vk::ImageView,
    color: Image,
    _depth: Image,
    framebuffer: Framebuffer,
}

impl MainTarget {
    /// `sampled`: see the field; otherwise the colour is read back each frame.
    /// `storage`: the march and trace passes write the colour too.
    pub fn new(device: &Arc<Device>, width: u32, height: u32, sampled: bool, storage: bool) -> Result<MainTarget> {
        let (final_layout, mut usage) = if sampled {
            // TRANSFER_SRC: `read_sampled` (the viewer's EXR screenshot).
            (
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_SRC,
            )
        } else {
            (vk::ImageLayout::TRANSFER_SRC_OPTIMAL, vk::ImageUsageFlags::TRANSFER_SRC)
        };
        if storage {
            usage |= vk::ImageUsageFlags::STORAGE;
        }
        let render_pass = RenderPass::new(
            device,
            "main pass",
            (MAIN_FORMAT, DEPTH_FORMAT),
            (final_layout, false),
            0,
        )?;
        let mut color = Image::new(
            device,
            "main colour",
            ImageDesc::d2(MAIN_FORMAT, width, height).usage(vk::ImageUsageFlags::COLOR_ATTACHMENT | usage),
        )?;
        let mut depth = Image::new(
            device,
            "main depth",
            ImageDesc::d2(DEPTH_FORMAT, width, height).usage(vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT),
        )?;
        let cv = color.view("main colour", vk::ImageViewType::TYPE_2D, 0, 1)?;
        let dv = depth.view("main depth", vk::ImageViewType::TYPE_2D, 0, 1)?;
        let framebuffer = Framebuffer::new(
            device,
            "main",
            &render_pass,
            &[cv, dv],
            vk::Extent2D { width, height },
            1,
        )?;
        Ok(MainTarget {
            width,
            height,
            render_pass,
            sampled,
            color_view: cv,
            color,
            _depth: depth,
            framebuffer,
        })
    }

    /// A host buffer the colour image is copied into (a token one when the
    /// colour is sampled instead).
    pub fn readback(&self, device: &Arc<Device>, name: &str) -> Result<Buffer> {
        let texels = if self.sampled {
            1
        } else {
            self.width as u64 * self.height as u64
        };
        Buffer::new(
            device,
            name,
            texels * texel_bytes(MAIN_FORMAT),
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )
    }

    /// The colour image.
    pub fn color(&self) -> &Image {
        &self.color
    }

    /// The colour's layout after the render pass, and the stage and access
    /// of whoever reads it next (the read-back copy, or the viewer's present
    /// pass).
    pub fn final_state(&self) -> (vk::ImageLayout, vk::PipelineStageFlags, vk::AccessFlags) {
        if self.sampled {
            (
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                vk::PipelineStageFlags::FRAGMENT_SHADER,
                vk::AccessFlags::SHADER_READ,
            )
        } else {
            (
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_READ,
            )
        }
    }

    /// Records the main view, and with `copy` the copy of its colour into
    /// `readback` (`Op::Main`: one pass, sky, meshes and the copy; with a
    /// trace pass after it, the trace pass copies).
    /// Returns the triangles drawn.
    pub fn record(
        &self,
        cmd: &Cmd<'_>,
        data: &FrameData,
        inputs: &ViewInputs<'_>,
        (readback, copy): (&Buffer, bool),
    ) -> u64 {
        let target = ViewTarget {
            name: "main",
            render_pass: &self.render_pass,
            framebuffer: &self.framebuffer,
            flip_y: true,
            area: None,
        };
        let calls: Vec<_> = data.main_calls.iter().map(|&c| (c, 0..1)).collect();
        let triangles = record_view(cmd, &target, inputs, MAIN_VIEW, &calls, &SKY_ONCE);
        // The render pass left the colour in TRANSFER_SRC_OPTIMAL (or, sampled,
        // SHADER_READ_ONLY_OPTIMAL), its writes made visible to transfers and
        // fragment shaders by the pass's outgoing dependency.
        if copy {
            self.copy(cmd, readback);
        }
        triangles
    }

    /// `sampled`: the colour as the last frame left it, RGBA f32, read back
    /// from and to the layout a fragment shader samples it in. Waits for the
    /// GPU; no frame may be writing or sampling it meanwhile.
    pub fn read_sampled(&self) -> Result<Vec<f32>> {
        let bytes = self.color.read_layers(0..1, 0, crate::vk::image::SHADER_READ)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }

    /// The colour copied into `readback` for the host (nothing when sampled).
    pub fn copy(&self, cmd: &Cmd<'_>, readback: &Buffer) {
        if !self.sampled {
            cmd.copy_image_to_buffer(&self.color, 0..1, readback);
            cmd.host_read_barrier();
        }
    }
}

/// A read-back buffer's linear RGBA, rows top to bottom.
pub fn pixels(readback: &Buffer) -> Vec<f32> {
    bytemuck::pod_collect_to_vec::<u8, f32>(readback.mapped())
}
