//! Getting bytes onto the GPU: one staging buffer for many uploads, and the
//! recorded copies (buffers, image layers, mip chains built by blits).

use super::command::Cmd;
use super::image::{Image, SHADER_READ, TRANSFER_DST, TRANSFER_SRC, UNDEFINED};
use super::{Buffer, Device};
use ash::vk;

/// Bytes gathered for one staging buffer, each piece at an offset a copy accepts.
#[derive(Default)]
pub struct StagingBytes {
    pub bytes: Vec<u8>,
}

impl StagingBytes {
    /// Appends `data` at a 16-byte boundary (texel-aligned for every format
    /// cubeflect uploads) and returns its offset.
    pub fn push(&mut self, data: &[u8]) -> u64 {
        while !self.bytes.len().is_multiple_of(16) {
            self.bytes.push(0);
        }
        let offset = self.bytes.len() as u64;
        self.bytes.extend_from_slice(data);
        offset
    }
}

/// Whether mip chains of `format` can be made by linear blits.
pub fn blit_supported(device: &Device, format: vk::Format) -> bool {
    let need = vk::FormatFeatureFlags::BLIT_SRC
        | vk::FormatFeatureFlags::BLIT_DST
        | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR;
    device.format_features(format).contains(need)
}

/// Copies `size` bytes at `offset` of `staging` to the start of `dst` (nothing
/// for an empty range: a zero-sized copy is invalid).
pub fn record_buffer_upload(cmd: &Cmd<'_>, staging: &Buffer, offset: u64, size: u64, dst: &Buffer) {
    if size > 0 {
        let region = vk::BufferCopy {
            src_offset: offset,
            dst_offset: 0,
            size,
        };
        cmd.copy_buffer(staging, dst, &[region]);
    }
}

/// Copies each layer (at `offsets` in `staging`) into mip 0, builds the mip
/// chain by halving blits, and leaves every level ready for sampling in
/// fragment shaders.
pub fn record_image_upload(cmd: &Cmd<'_>, staging: &Buffer, image: &Image, offsets: &[u64]) {
    let d = image.desc;
    let aspect = vk::ImageAspectFlags::COLOR;
    let level = |mip: u32| vk::ImageSubresourceRange {
        aspect_mask: aspect,
        base_mip_level: mip,
        level_count: 1,
        base_array_layer: 0,
        layer_count: d.layers,
    };
    cmd.image_barrier(image, image.all(), UNDEFINED, TRANSFER_DST);
    let regions: Vec<_> = offsets
        .iter()
        .enumerate()
        .map(|(layer, &offset)| vk::BufferImageCopy {
            buffer_offset: offset,
            buffer_row_length: 0,
            buffer_image_height: 0,
            image_subresource: vk::ImageSubresourceLayers {
                aspect_mask: aspect,
                mip_level: 0,
                base_array_layer: layer as u32,
                layer_count: 1,
            },
            image_offset: vk::Offset3D::default(),
            image_extent: vk::Extent3D {
                width: d.width,
                height: d.height,
                depth: 1,
            },
        })
        .collect();
    cmd.copy_buffer_to_image(staging, image, &regions);
    let (mut w, mut h) = (d.width as i32, d.height as i32);
    for mip in 1..d.mip_levels {
        // Level mip-1 is complete: make it the blit source.
        cmd.image_barrier(image, level(mip - 1), TRANSFER_DST, TRANSFER_SRC);
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let sub = |m: u32| vk::ImageSubresourceLayers {
            aspect_mask: aspect,
            mip_level: m,
            base_array_layer: 0,
            layer_count: d.layers,
        };
        cmd.blit_within(
            image,
            vk::ImageBlit {
                src_subresource: sub(mip - 1),
                src_offsets: [vk::Offset3D::default(), vk::Offset3D { x: w, y: h, z: 1 }],
                dst_subresource: sub(mip),
                dst_offsets: [vk::Offset3D::default(), vk::Offset3D { x: nw, y: nh, z: 1 }],
            },
        );
        cmd.image_barrier(image, level(mip - 1), TRANSFER_SRC, SHADER_READ);
        (w, h) = (nw, nh);
    }
    cmd.image_barrier(image, level(d.mip_levels - 1), TRANSFER_DST, SHADER_READ);
}
