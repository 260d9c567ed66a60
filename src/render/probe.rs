//! Dynamic cubemap probes, per-face strategy: one RGBA16F cube image per
//! reflector, a 2D view and a framebuffer per face, one depth image shared by
//! every face (faces render one after another; the render pass's external
//! dependency orders their depth writes).

use super::camera::CubeFace;
use super::gpu::FrameData;
use super::pass::{record_view, ViewInputs, ViewTarget};
use crate::error::Result;
use crate::vk::image::barrier;
use crate::vk::pipeline::{Framebuffer, RenderPass};
use crate::vk::{Buffer, Device, Image, ImageDesc};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub const PROBE_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

pub struct ProbeCube {
    pub name: String,
    pub image: Image,
    /// The cube view the mirror samples.
    pub cube_view: vk::ImageView,
    /// One framebuffer per face, in +X, -X, +Y, -Y, +Z, -Z order.
    pub framebuffers: Vec<Framebuffer>,
}

pub struct ProbeTargets {
    pub size: u32,
    pub render_pass: RenderPass,
    pub cubes: Vec<ProbeCube>,
    _depth: Image,
}

impl ProbeTargets {
    /// `names` are the reflectors' names, one probe each.
    pub fn new(device: &Arc<Device>, size: u32, names: &[String]) -> Result<ProbeTargets> {
        let render_pass = RenderPass::new(
            device,
            "probe face pass",
            PROBE_FORMAT,
            DEPTH_FORMAT,
            vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        )?;
        let mut depth = Image::new(
            device,
            "probe depth (shared by every face)",
            ImageDesc::d2(DEPTH_FORMAT, size, size).usage(vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT),
        )?;
        let depth_view = depth.view("probe depth", vk::ImageViewType::TYPE_2D, 0, 1)?;
        let extent = vk::Extent2D {
            width: size,
            height: size,
        };
        let mut cubes = Vec::with_capacity(names.len());
        for name in names {
            let mut image = Image::new(
                device,
                &format!("probe {name}"),
                ImageDesc::cube(PROBE_FORMAT, size).usage(
                    vk::ImageUsageFlags::COLOR_ATTACHMENT
                        | vk::ImageUsageFlags::SAMPLED
                        | vk::ImageUsageFlags::TRANSFER_SRC,
                ),
            )?;
            let cube_view = image.view(&format!("probe {name} cube"), vk::ImageViewType::CUBE, 0, 6)?;
            let mut framebuffers = Vec::with_capacity(6);
            for face in CubeFace::ALL {
                let label = format!("probe {name} face {}", face.label());
                let view = image.view(&label, vk::ImageViewType::TYPE_2D, face.layer(), 1)?;
                framebuffers.push(Framebuffer::new(
                    device,
                    &label,
                    &render_pass,
                    &[view, depth_view],
                    extent,
                )?);
            }
            cubes.push(ProbeCube {
                name: name.clone(),
                image,
                cube_view,
                framebuffers,
            });
        }
        Ok(ProbeTargets {
            size,
            render_pass,
            cubes,
            _depth: depth,
        })
    }

    /// Records every planned face of every probe. Pass indices follow
    /// `FrameData`: probe p's face f is pass 1 + 6p + f.
    pub fn record(&self, device: &Device, cmd: vk::CommandBuffer, data: &FrameData, inputs: &ViewInputs<'_>) {
        let extent = vk::Extent2D {
            width: self.size,
            height: self.size,
        };
        let mut pass_index = 1;
        for cube in &self.cubes {
            for (f, fb) in cube.framebuffers.iter().enumerate() {
                let name = format!("probe {} face {}", cube.name, CubeFace::ALL[f].label());
                let target = ViewTarget {
                    name: &name,
                    render_pass: self.render_pass.raw,
                    framebuffer: fb.raw,
                    extent,
                    flip_y: false,
                };
                record_view(device, cmd, &target, inputs, pass_index as u32, &data.calls[pass_index]);
                pass_index += 1;
            }
        }
    }

    /// Reads probe `index` back: six faces of RGBA f32, rows from the face
    /// image's first row, as `texture(samplerCube, dir)` sees them.
    pub fn read_back(&self, device: &Arc<Device>, index: usize) -> Result<Vec<Vec<f32>>> {
        let cube = &self.cubes[index];
        let texels = (self.size * self.size) as usize;
        let bytes = (texels * 8 * 6) as u64;
        let buffer = Buffer::new(
            device,
            "probe read-back",
            bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        device.submit_and_wait("read probe", |cmd| {
            let range = cube.image.all();
            barrier(
                device,
                cmd,
                cube.image.raw,
                range,
                (
                    vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    vk::PipelineStageFlags::FRAGMENT_SHADER,
                    vk::AccessFlags::SHADER_READ,
                ),
                (
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::AccessFlags::TRANSFER_READ,
                ),
            );
            let region = vk::BufferImageCopy {
                buffer_offset: 0,
                buffer_row_length: 0,
                buffer_image_height: 0,
                image_subresource: vk::ImageSubresourceLayers {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    mip_level: 0,
                    base_array_layer: 0,
                    layer_count: 6,
                },
                image_offset: vk::Offset3D::default(),
                image_extent: vk::Extent3D {
                    width: self.size,
                    height: self.size,
                    depth: 1,
                },
            };
            unsafe {
                device.raw.cmd_copy_image_to_buffer(
                    cmd,
                    cube.image.raw,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    buffer.raw,
                    &[region],
                )
            };
            barrier(
                device,
                cmd,
                cube.image.raw,
                range,
                (
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::AccessFlags::TRANSFER_READ,
                ),
                (
                    vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    vk::PipelineStageFlags::FRAGMENT_SHADER,
                    vk::AccessFlags::SHADER_READ,
                ),
            );
            host_read_barrier(device, cmd);
            Ok(())
        })?;
        let halves: Vec<u16> = bytemuck::pod_collect_to_vec(buffer.mapped());
        let floats: Vec<f32> = halves.iter().map(|&h| half_to_f32(h)).collect();
        Ok(floats.chunks_exact(texels * 4).map(<[f32]>::to_vec).collect())
    }
}

/// Makes transfer writes visible to the host once the fence has been waited on.
pub fn host_read_barrier(device: &Device, cmd: vk::CommandBuffer) {
    let b = vk::MemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
        .dst_access_mask(vk::AccessFlags::HOST_READ);
    unsafe {
        device.raw.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::HOST,
            vk::DependencyFlags::empty(),
            &[b],
            &[],
            &[],
        )
    };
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
    use super::half_to_f32;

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
}
