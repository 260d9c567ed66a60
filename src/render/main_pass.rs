//! The main camera pass: the scene drawn from the eye into an RGBA32F image
//! at the supersampled size, then copied to a host buffer.

use super::gpu::{FrameData, MAIN_PASS};
use super::pass::{record_view, ViewInputs, ViewTarget};
use super::probe::DEPTH_FORMAT;
use crate::error::Result;
use crate::vk::image::host_read_barrier;
use crate::vk::pipeline::{Framebuffer, RenderPass};
use crate::vk::{Buffer, Device, Image, ImageDesc};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub const MAIN_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

pub struct MainTarget {
    pub width: u32,
    pub height: u32,
    pub render_pass: RenderPass,
    color: Image,
    _depth: Image,
    framebuffer: Framebuffer,
    readback: Buffer,
}

impl MainTarget {
    pub fn new(device: &Arc<Device>, width: u32, height: u32) -> Result<MainTarget> {
        let render_pass = RenderPass::new(
            device,
            "main pass",
            MAIN_FORMAT,
            DEPTH_FORMAT,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            0,
        )?;
        let mut color = Image::new(
            device,
            "main colour",
            ImageDesc::d2(MAIN_FORMAT, width, height)
                .usage(vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC),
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
        let readback = Buffer::new(
            device,
            "main read-back",
            width as u64 * height as u64 * 16,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        Ok(MainTarget {
            width,
            height,
            render_pass,
            color,
            _depth: depth,
            framebuffer,
            readback,
        })
    }

    /// Records the main view and the copy of its colour into the read-back buffer.
    pub fn record(&self, device: &Device, cmd: vk::CommandBuffer, data: &FrameData, inputs: &ViewInputs<'_>) {
        let target = ViewTarget {
            name: "main".into(),
            render_pass: self.render_pass.raw,
            framebuffer: self.framebuffer.raw,
            extent: vk::Extent2D {
                width: self.width,
                height: self.height,
            },
            flip_y: true,
        };
        record_view(device, cmd, &target, inputs, MAIN_PASS, &data.main_calls, 1);
        // The render pass left the colour in TRANSFER_SRC_OPTIMAL, its writes made
        // visible to transfers by the pass's outgoing dependency.
        let region = vk::BufferImageCopy {
            buffer_offset: 0,
            buffer_row_length: 0,
            buffer_image_height: 0,
            image_subresource: vk::ImageSubresourceLayers {
                aspect_mask: vk::ImageAspectFlags::COLOR,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            },
            image_offset: vk::Offset3D::default(),
            image_extent: vk::Extent3D {
                width: self.width,
                height: self.height,
                depth: 1,
            },
        };
        unsafe {
            device.raw.cmd_copy_image_to_buffer(
                cmd,
                self.color.raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                self.readback.raw,
                &[region],
            )
        };
        host_read_barrier(device, cmd);
    }

    /// The last frame's linear RGBA, rows top to bottom.
    pub fn pixels(&self) -> Vec<f32> {
        bytemuck::pod_collect_to_vec::<u8, f32>(self.readback.mapped())
    }
}
