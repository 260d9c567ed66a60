//! Images (2D, cube, layered) with their memory and views, sampled textures,
//! and samplers. Dropping one retires it to the deletion queue.

use super::census::HandleKind;
use super::deletion::Retired;
use super::Device;
use crate::error::Result;
use ash::vk;
use gpu_allocator::vulkan::Allocation;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageDesc {
    pub format: vk::Format,
    pub width: u32,
    pub height: u32,
    pub layers: u32,
    pub mip_levels: u32,
    pub cube: bool,
    pub usage: vk::ImageUsageFlags,
}

impl ImageDesc {
    pub fn d2(format: vk::Format, width: u32, height: u32) -> Self {
        ImageDesc {
            format,
            width,
            height,
            layers: 1,
            mip_levels: 1,
            cube: false,
            usage: vk::ImageUsageFlags::SAMPLED,
        }
    }

    /// A cube-compatible image of six square layers in +X, -X, +Y, -Y, +Z, -Z order.
    pub fn cube(format: vk::Format, size: u32) -> Self {
        ImageDesc {
            layers: 6,
            cube: true,
            ..Self::d2(format, size, size)
        }
    }

    pub fn usage(mut self, usage: vk::ImageUsageFlags) -> Self {
        self.usage = usage;
        self
    }

    pub fn mips(mut self, levels: u32) -> Self {
        self.mip_levels = levels;
        self
    }

    pub fn aspect(&self) -> vk::ImageAspectFlags {
        match self.format {
            vk::Format::D32_SFLOAT | vk::Format::D16_UNORM | vk::Format::X8_D24_UNORM_PACK32 => {
                vk::ImageAspectFlags::DEPTH
            }
            _ => vk::ImageAspectFlags::COLOR,
        }
    }
}

/// Number of mip levels of a full chain for a `w` x `h` image.
pub fn full_mip_count(w: u32, h: u32) -> u32 {
    32 - w.max(h).max(1).leading_zeros()
}

pub struct Image {
    pub raw: vk::Image,
    pub desc: ImageDesc,
    allocation: Option<Allocation>,
    views: Vec<vk::ImageView>,
    device: Arc<Device>,
}

impl Image {
    pub fn new(device: &Arc<Device>, name: &str, desc: ImageDesc) -> Result<Image> {
        let info = vk::ImageCreateInfo::default()
            .flags(if desc.cube {
                vk::ImageCreateFlags::CUBE_COMPATIBLE
            } else {
                vk::ImageCreateFlags::empty()
            })
            .image_type(vk::ImageType::TYPE_2D)
            .format(desc.format)
            .extent(vk::Extent3D {
                width: desc.width,
                height: desc.height,
                depth: 1,
            })
            .mip_levels(desc.mip_levels)
            .array_layers(desc.layers)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(desc.usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        // SAFETY: a valid create info on a live device.
        let raw = unsafe { device.raw.create_image(&info, None) }?;
        device.census.created(HandleKind::Image, 1);
        // Owned at once: an error below retires the handle through Drop.
        let mut image = Image {
            raw,
            desc,
            allocation: None,
            views: Vec::new(),
            device: device.clone(),
        };
        // SAFETY: the image was just created on this device.
        let requirements = unsafe { device.raw.get_image_memory_requirements(raw) };
        let allocation =
            image
                .allocation
                .insert(device.allocate(name, requirements, MemoryLocation::GpuOnly, false)?);
        // SAFETY: fresh memory of the required size and alignment, bound once.
        unsafe {
            device
                .raw
                .bind_image_memory(raw, allocation.memory(), allocation.offset())
        }?;
        device.set_name(raw, name);
        Ok(image)
    }

    /// A view of `layers` starting at `base_layer` (all mips); the image keeps it
    /// and destroys it with itself.
    pub fn view(
        &mut self,
        name: &str,
        view_type: vk::ImageViewType,
        base_layer: u32,
        layers: u32,
    ) -> Result<vk::ImageView> {
        let levels = 0..self.desc.mip_levels;
        self.view_levels(name, view_type, base_layer..base_layer + layers, levels)
    }

    /// A view of some layers and mip levels (an attachment takes one level).
    pub fn view_levels(
        &mut self,
        name: &str,
        view_type: vk::ImageViewType,
        layers: std::ops::Range<u32>,
        levels: std::ops::Range<u32>,
    ) -> Result<vk::ImageView> {
        let info = vk::ImageViewCreateInfo::default()
            .image(self.raw)
            .view_type(view_type)
            .format(self.desc.format)
            .subresource_range(vk::ImageSubresourceRange {
                aspect_mask: self.desc.aspect(),
                base_mip_level: levels.start,
                level_count: levels.len() as u32,
                base_array_layer: layers.start,
                layer_count: layers.len() as u32,
            });
        // SAFETY: a view of this live image's own subresources.
        let view = unsafe { self.device.raw.create_image_view(&info, None) }?;
        self.device.census.created(HandleKind::ImageView, 1);
        self.device.set_name(view, name);
        self.views.push(view);
        Ok(view)
    }

    /// Reads mip `level` of `layers` back, tightly packed in layer order,
    /// from and back to `state` (the image's layout and last use). Waits for
    /// the GPU: a test and measurement path, not a fast one.
    pub fn read_layers(&self, layers: std::ops::Range<u32>, level: u32, state: ImageState) -> Result<Vec<u8>> {
        let (w, h) = ((self.desc.width >> level).max(1), (self.desc.height >> level).max(1));
        let bytes = w as u64 * h as u64 * texel_bytes(self.desc.format) * layers.len() as u64;
        let buffer = super::Buffer::new(
            &self.device,
            "image read-back",
            bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        self.device.submit_and_wait("read image back", |cmd| {
            let range = vk::ImageSubresourceRange {
                base_mip_level: level,
                level_count: 1,
                base_array_layer: layers.start,
                layer_count: layers.len() as u32,
                ..self.all()
            };
            cmd.image_barrier(self, range, state, TRANSFER_SRC);
            cmd.copy_level_to_buffer(self, layers.clone(), level, &buffer);
            cmd.image_barrier(self, range, TRANSFER_SRC, state);
            cmd.host_read_barrier();
            Ok(())
        })?;
        Ok(buffer.mapped().to_vec())
    }

    /// The subresource range of every mip and layer.
    pub fn all(&self) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange {
            aspect_mask: self.desc.aspect(),
            base_mip_level: 0,
            level_count: self.desc.mip_levels,
            base_array_layer: 0,
            layer_count: self.desc.layers,
        }
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        let views = std::mem::take(&mut self.views);
        self.device
            .retire(Retired::Image(self.raw, views, self.allocation.take()));
    }
}

/// An image's layout with the stage and access that last touched it (or will next).
pub type ImageState = (vk::ImageLayout, vk::PipelineStageFlags, vk::AccessFlags);

pub const UNDEFINED: ImageState = (
    vk::ImageLayout::UNDEFINED,
    vk::PipelineStageFlags::TOP_OF_PIPE,
    vk::AccessFlags::empty(),
);
pub const TRANSFER_DST: ImageState = (
    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
    vk::PipelineStageFlags::TRANSFER,
    vk::AccessFlags::TRANSFER_WRITE,
);
pub const TRANSFER_SRC: ImageState = (
    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
    vk::PipelineStageFlags::TRANSFER,
    vk::AccessFlags::TRANSFER_READ,
);
pub const SHADER_READ: ImageState = (
    vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    vk::PipelineStageFlags::FRAGMENT_SHADER,
    vk::AccessFlags::SHADER_READ,
);

pub struct Sampler {
    pub raw: vk::Sampler,
    device: Arc<Device>,
}

impl Sampler {
    pub fn new(device: &Arc<Device>, name: &str, address: vk::SamplerAddressMode, mipmaps: bool) -> Result<Sampler> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .mipmap_mode(vk::SamplerMipmapMode::LINEAR)
            .address_mode_u(address)
            .address_mode_v(address)
            .address_mode_w(address)
            .min_lod(0.0)
            .max_lod(if mipmaps { vk::LOD_CLAMP_NONE } else { 0.0 });
        Self::from_info(device, name, &info)
    }

    /// Nearest texel, level 0: for shaders that texelFetch, on formats that
    /// may lack linear filtering (depth, R32F).
    pub fn nearest(device: &Arc<Device>, name: &str) -> Result<Sampler> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::NEAREST)
            .min_filter(vk::Filter::NEAREST)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .min_lod(0.0)
            .max_lod(vk::LOD_CLAMP_NONE);
        Self::from_info(device, name, &info)
    }

    pub fn from_info(device: &Arc<Device>, name: &str, info: &vk::SamplerCreateInfo<'_>) -> Result<Sampler> {
        // SAFETY: a valid create info on a live device.
        let raw = unsafe { device.raw.create_sampler(info, None) }?;
        device.census.created(HandleKind::Sampler, 1);
        device.set_name(raw, name);
        Ok(Sampler {
            raw,
            device: device.clone(),
        })
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        self.device.retire(Retired::Sampler(self.raw));
    }
}

/// A sampled image: the image and the view shaders read (every layer and mip;
/// a cube view for cube images).
pub struct Texture {
    pub image: Image,
    pub view: vk::ImageView,
}

impl Texture {
    pub fn new(device: &Arc<Device>, name: &str, desc: ImageDesc) -> Result<Texture> {
        let mut image = Image::new(device, name, desc)?;
        let view_type = if desc.cube {
            vk::ImageViewType::CUBE
        } else {
            vk::ImageViewType::TYPE_2D
        };
        let view = image.view(name, view_type, 0, desc.layers)?;
        Ok(Texture { image, view })
    }
}

/// Bytes per texel of the formats cubeflect uses.
pub fn texel_bytes(format: vk::Format) -> u64 {
    match format {
        vk::Format::R8G8B8A8_UNORM | vk::Format::R8G8B8A8_SRGB | vk::Format::D32_SFLOAT | vk::Format::R32_SFLOAT => 4,
        vk::Format::R16G16B16A16_SFLOAT => 8,
        vk::Format::R32G32B32A32_SFLOAT => 16,
        // Invariant: every format cubeflect creates is listed above.
        other => panic!("texel size of {other:?} is not known"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texel_sizes_follow_the_formats() {
        assert_eq!(texel_bytes(vk::Format::R16G16B16A16_SFLOAT), 8);
        assert_eq!(texel_bytes(vk::Format::R32G32B32A32_SFLOAT), 16);
        assert_eq!(texel_bytes(vk::Format::D32_SFLOAT), 4);
        assert_eq!(full_mip_count(256, 64), 9);
        assert_eq!(full_mip_count(1, 1), 1);
    }
}
