//! Scene data on the GPU: one vertex and one index buffer for every mesh,
//! material and environment textures, the samplers, and the placeholder images
//! that fill unused descriptor slots.

use crate::error::{Error, Result};
use crate::scene::{Environment, EnvironmentImage, Scene};
use crate::vk::image::{barrier, full_mip_count, memory_barrier, SHADER_READ, TRANSFER_DST, TRANSFER_SRC, UNDEFINED};
use crate::vk::{Buffer, Device, Image, ImageDesc, Sampler};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Where a mesh lies in the shared buffers.
#[derive(Debug, Clone, Copy)]
pub struct MeshRange {
    pub first_index: u32,
    pub index_count: u32,
    pub vertex_offset: i32,
}

pub struct SceneResources {
    pub vertices: Buffer,
    pub indices: Buffer,
    pub meshes: Vec<MeshRange>,
    /// Material textures with their sampled views, in `Scene::textures` order.
    pub textures: Vec<(Image, vk::ImageView)>,
    pub env_cube: (Image, vk::ImageView),
    pub env_equirect: (Image, vk::ImageView),
    /// 1x1 white texture for empty texture slots.
    pub white: (Image, vk::ImageView),
    /// 1x1 black cube for empty probe slots.
    pub black_cube: (Image, vk::ImageView),
    pub repeat_sampler: Sampler,
    pub clamp_sampler: Sampler,
    pub equirect_sampler: Sampler,
}

/// An image to upload: its RGBA8 layers and whether to build a mip chain.
struct Upload<'a> {
    name: String,
    format: vk::Format,
    width: u32,
    height: u32,
    layers: Vec<&'a [u8]>,
    cube: bool,
    mips: bool,
}

impl SceneResources {
    pub fn new(device: &Arc<Device>, scene: &Scene) -> Result<SceneResources> {
        let limit = device.info.max_image_dimension_2d;
        for t in &scene.textures {
            if t.width > limit || t.height > limit {
                return Err(Error::BadInput(format!(
                    "{}: texture is {}x{}, above this device's maxImageDimension2D {limit}",
                    t.path.display(),
                    t.width,
                    t.height
                )));
            }
        }
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut meshes = Vec::new();
        for m in &scene.meshes {
            meshes.push(MeshRange {
                first_index: indices.len() as u32,
                index_count: m.indices.len() as u32,
                vertex_offset: vertices.len() as i32,
            });
            vertices.extend_from_slice(&m.vertices);
            indices.extend_from_slice(&m.indices);
        }
        let vertex_bytes: &[u8] = bytemuck::cast_slice(&vertices);
        let index_bytes: &[u8] = bytemuck::cast_slice(&indices);
        let vertex_buffer = Buffer::new(
            device,
            "scene vertices",
            vertex_bytes.len() as u64,
            vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        let index_buffer = Buffer::new(
            device,
            "scene indices",
            index_bytes.len() as u64,
            vk::BufferUsageFlags::INDEX_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;

        let white_px = [255u8; 4];
        let black_px = [0u8, 0, 0, 255];
        let env_faces: Vec<&EnvironmentImage>;
        let mut uploads = vec![
            Upload {
                name: "placeholder white".into(),
                format: vk::Format::R8G8B8A8_UNORM,
                width: 1,
                height: 1,
                layers: vec![&white_px],
                cube: false,
                mips: false,
            },
            Upload {
                name: "placeholder black cube".into(),
                format: vk::Format::R8G8B8A8_UNORM,
                width: 1,
                height: 1,
                layers: vec![&black_px; 6],
                cube: true,
                mips: false,
            },
        ];
        uploads.push(match &scene.environment {
            Environment::Faces(faces) => {
                env_faces = faces.iter().collect();
                Upload {
                    name: "environment cube".into(),
                    format: vk::Format::R8G8B8A8_SRGB,
                    width: env_faces[0].width,
                    height: env_faces[0].height,
                    layers: env_faces.iter().map(|f| f.rgba8.as_slice()).collect(),
                    cube: true,
                    mips: false,
                }
            }
            _ => Upload {
                name: "environment cube (unused)".into(),
                format: vk::Format::R8G8B8A8_UNORM,
                width: 1,
                height: 1,
                layers: vec![&black_px; 6],
                cube: true,
                mips: false,
            },
        });
        uploads.push(match &scene.environment {
            Environment::Equirect(img) => Upload {
                name: "environment equirect".into(),
                format: vk::Format::R8G8B8A8_SRGB,
                width: img.width,
                height: img.height,
                layers: vec![&img.rgba8],
                cube: false,
                mips: false,
            },
            _ => Upload {
                name: "environment equirect (unused)".into(),
                format: vk::Format::R8G8B8A8_UNORM,
                width: 1,
                height: 1,
                layers: vec![&black_px],
                cube: false,
                mips: false,
            },
        });
        for t in &scene.textures {
            uploads.push(Upload {
                name: format!("texture {}", t.path.display()),
                format: vk::Format::R8G8B8A8_SRGB,
                width: t.width,
                height: t.height,
                layers: vec![&t.rgba8],
                cube: false,
                mips: true,
            });
        }
        let can_blit = blit_supported(device, vk::Format::R8G8B8A8_SRGB);

        // One staging buffer for every byte that goes up.
        let mut staging_bytes = vertex_bytes.to_vec();
        let index_offset = staging_bytes.len();
        staging_bytes.extend_from_slice(index_bytes);
        let mut image_offsets = Vec::new();
        for u in &uploads {
            let mut offsets = Vec::new();
            for layer in &u.layers {
                // Copies from a buffer want texel-aligned offsets; 16 covers every format.
                while !staging_bytes.len().is_multiple_of(16) {
                    staging_bytes.push(0);
                }
                offsets.push(staging_bytes.len() as u64);
                staging_bytes.extend_from_slice(layer);
            }
            image_offsets.push(offsets);
        }
        let staging = Buffer::with_data(
            device,
            "upload staging",
            &staging_bytes,
            vk::BufferUsageFlags::TRANSFER_SRC,
        )?;

        let mut images = Vec::new();
        for u in &uploads {
            let mips = if u.mips && can_blit {
                full_mip_count(u.width, u.height)
            } else {
                1
            };
            let mut usage = vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST;
            if mips > 1 {
                usage |= vk::ImageUsageFlags::TRANSFER_SRC;
            }
            let desc = if u.cube {
                ImageDesc::cube(u.format, u.width)
            } else {
                ImageDesc::d2(u.format, u.width, u.height)
            };
            let mut image = Image::new(device, &u.name, desc.usage(usage).mips(mips))?;
            let view_type = if u.cube {
                vk::ImageViewType::CUBE
            } else {
                vk::ImageViewType::TYPE_2D
            };
            let view = image.view(&u.name, view_type, 0, desc.layers)?;
            images.push((image, view));
        }

        device.submit_and_wait("upload scene", |cmd| {
            let raw = &device.raw;
            // An empty scene has no geometry; a zero-sized copy is invalid.
            for (dst, offset, size) in [
                (vertex_buffer.raw, 0, vertex_bytes.len()),
                (index_buffer.raw, index_offset, index_bytes.len()),
            ] {
                if size > 0 {
                    let region = vk::BufferCopy {
                        src_offset: offset as u64,
                        dst_offset: 0,
                        size: size as u64,
                    };
                    unsafe { raw.cmd_copy_buffer(cmd, staging.raw, dst, &[region]) };
                }
            }
            for ((image, _), offsets) in images.iter().zip(&image_offsets) {
                record_image_upload(device, cmd, staging.raw, image, offsets);
            }
            // Vertex and index data are read by the passes that follow.
            memory_barrier(
                device,
                cmd,
                (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE),
                (
                    vk::PipelineStageFlags::VERTEX_INPUT,
                    vk::AccessFlags::VERTEX_ATTRIBUTE_READ | vk::AccessFlags::INDEX_READ,
                ),
            );
            Ok(())
        })?;
        drop(staging);

        let mut images = images.into_iter();
        let mut next = || images.next().expect("one image per upload");
        let white = next();
        let black_cube = next();
        let env_cube = next();
        let env_equirect = next();
        let textures: Vec<_> = images.collect();
        Ok(SceneResources {
            vertices: vertex_buffer,
            indices: index_buffer,
            meshes,
            textures,
            env_cube,
            env_equirect,
            white,
            black_cube,
            repeat_sampler: Sampler::new(device, "repeat", vk::SamplerAddressMode::REPEAT, true)?,
            clamp_sampler: Sampler::new(device, "clamp", vk::SamplerAddressMode::CLAMP_TO_EDGE, false)?,
            equirect_sampler: {
                // u wraps around the horizon, v stops at the poles.
                let info = vk::SamplerCreateInfo::default()
                    .mag_filter(vk::Filter::LINEAR)
                    .min_filter(vk::Filter::LINEAR)
                    .address_mode_u(vk::SamplerAddressMode::REPEAT)
                    .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                    .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                    .max_lod(0.0);
                Sampler::from_info(device, "equirect", &info)?
            },
        })
    }
}

fn blit_supported(device: &Device, format: vk::Format) -> bool {
    let props = unsafe {
        device
            .instance
            .get_physical_device_format_properties(device.physical, format)
    };
    let need = vk::FormatFeatureFlags::BLIT_SRC
        | vk::FormatFeatureFlags::BLIT_DST
        | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR;
    props.optimal_tiling_features.contains(need)
}

/// Copies each layer into mip 0, builds the mip chain by halving blits, and
/// leaves every level ready for sampling in fragment shaders.
fn record_image_upload(device: &Device, cmd: vk::CommandBuffer, staging: vk::Buffer, image: &Image, offsets: &[u64]) {
    let d = image.desc;
    let raw = &device.raw;
    let aspect = vk::ImageAspectFlags::COLOR;
    let level = |mip: u32| vk::ImageSubresourceRange {
        aspect_mask: aspect,
        base_mip_level: mip,
        level_count: 1,
        base_array_layer: 0,
        layer_count: d.layers,
    };
    barrier(device, cmd, image.raw, image.all(), UNDEFINED, TRANSFER_DST);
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
    unsafe { raw.cmd_copy_buffer_to_image(cmd, staging, image.raw, vk::ImageLayout::TRANSFER_DST_OPTIMAL, &regions) };
    let (mut w, mut h) = (d.width as i32, d.height as i32);
    for mip in 1..d.mip_levels {
        // Level mip-1 is complete: make it the blit source.
        barrier(device, cmd, image.raw, level(mip - 1), TRANSFER_DST, TRANSFER_SRC);
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let sub = |m: u32| vk::ImageSubresourceLayers {
            aspect_mask: aspect,
            mip_level: m,
            base_array_layer: 0,
            layer_count: d.layers,
        };
        let blit = vk::ImageBlit {
            src_subresource: sub(mip - 1),
            src_offsets: [vk::Offset3D::default(), vk::Offset3D { x: w, y: h, z: 1 }],
            dst_subresource: sub(mip),
            dst_offsets: [vk::Offset3D::default(), vk::Offset3D { x: nw, y: nh, z: 1 }],
        };
        unsafe {
            raw.cmd_blit_image(
                cmd,
                image.raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                image.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[blit],
                vk::Filter::LINEAR,
            )
        };
        barrier(device, cmd, image.raw, level(mip - 1), TRANSFER_SRC, SHADER_READ);
        (w, h) = (nw, nh);
    }
    barrier(
        device,
        cmd,
        image.raw,
        level(d.mip_levels - 1),
        TRANSFER_DST,
        SHADER_READ,
    );
}
