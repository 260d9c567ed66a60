//! Sampled images made from bytes on the host: material textures, the
//! environment, placeholders. All go up through one staging buffer.

use crate::error::Result;
use crate::vk::upload::{blit_supported, record_image_upload, StagingBytes};
use crate::vk::{Buffer, Device, ImageDesc, Texture};
use ash::vk;
use std::sync::Arc;

/// An image to upload: its layers' texels and whether to build a mip chain.
pub struct Upload<'a> {
    pub name: String,
    pub format: vk::Format,
    pub width: u32,
    pub height: u32,
    /// One layer, or six for a cube (Vulkan's face order).
    pub layers: Vec<&'a [u8]>,
    pub mips: bool,
}

impl<'a> Upload<'a> {
    /// A 1x1 texture of one RGBA8 texel (`layers` 6: a cube).
    pub fn solid(name: &str, texel: &'a [u8; 4], layers: usize) -> Upload<'a> {
        Upload {
            name: name.into(),
            format: vk::Format::R8G8B8A8_UNORM,
            width: 1,
            height: 1,
            layers: vec![texel; layers],
            mips: false,
        }
    }

    /// An sRGB image the scene loaded.
    pub fn srgb(name: String, width: u32, height: u32, layers: Vec<&'a [u8]>, mips: bool) -> Upload<'a> {
        Upload {
            name,
            format: vk::Format::R8G8B8A8_SRGB,
            width,
            height,
            layers,
            mips,
        }
    }
}

impl<'a> Upload<'a> {
    /// A linear HDR image the scene loaded: RGBA half floats (their bits).
    pub fn half(name: String, width: u32, height: u32, layers: Vec<&'a [u16]>, mips: bool) -> Upload<'a> {
        Upload {
            name,
            format: vk::Format::R16G16B16A16_SFLOAT,
            width,
            height,
            layers: layers.into_iter().map(bytemuck::cast_slice).collect(),
            mips,
        }
    }
}

/// Creates and fills every texture, in order, in one submission.
pub fn upload_textures(device: &Arc<Device>, uploads: &[Upload<'_>]) -> Result<Vec<Texture>> {
    let mut staging_bytes = StagingBytes::default();
    let offsets: Vec<Vec<u64>> = uploads
        .iter()
        .map(|u| u.layers.iter().map(|l| staging_bytes.push(l)).collect())
        .collect();
    let mut textures = Vec::with_capacity(uploads.len());
    for u in uploads {
        // Without blits (and linear filtering) of the format, one level:
        // the picture is then what it was before mips, aliasing and all.
        let mips = if u.mips && blit_supported(device, u.format) {
            crate::vk::image::full_mip_count(u.width, u.height)
        } else {
            1
        };
        let mut usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
        if mips > 1 {
            usage |= vk::ImageUsageFlags::TRANSFER_SRC;
        }
        let desc = if u.layers.len() == 6 {
            ImageDesc::cube(u.format, u.width)
        } else {
            ImageDesc::d2(u.format, u.width, u.height)
        };
        textures.push(Texture::new(device, &u.name, desc.usage(usage).mips(mips))?);
    }
    let staging = Buffer::with_data(
        device,
        "texture staging",
        &staging_bytes.bytes,
        vk::BufferUsageFlags::TRANSFER_SRC,
    )?;
    device.submit_and_wait("upload textures", |cmd| {
        for (t, offsets) in textures.iter().zip(&offsets) {
            record_image_upload(cmd, &staging, &t.image, offsets);
        }
        Ok(())
    })?;
    Ok(textures)
}
