//! Dynamic cubemap probes: one RGBA16F cube image per reflector and slot (two
//! slots when bounce rounds ping-pong), rendered by one of three strategies:
//! - per-face: a 2D view and a framebuffer per face, six passes sharing one
//!   depth image (the render pass's external dependency orders their depth writes);
//! - multiview: one pass with view mask 0b111111 into a 2D-array view of the
//!   cube and a six-layer depth image; the vertex shader picks the face with
//!   gl_ViewIndex;
//! - layered: one pass over a six-layer framebuffer, every draw instanced six
//!   times, the vertex shader writing gl_Layer = gl_InstanceIndex.

use super::frame_data::DrawCall;
use super::pass::{record_view, ViewInputs, ViewTarget};
use super::plan::ProbeRender;
use crate::error::Result;
use crate::gpu_scene::camera::CubeFace;
use crate::gpu_scene::texture::{upload_textures, Upload};
use crate::scene::Strategy;
use crate::vk::image::{texel_bytes, SHADER_READ, TRANSFER_SRC};
use crate::vk::pipeline::{Framebuffer, RenderPass};
use crate::vk::{Buffer, Cmd, Device, Image, ImageDesc, Texture};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub const PROBE_FORMAT: vk::Format = vk::Format::R16G16B16A16_SFLOAT;
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
/// All six cube faces.
pub const ALL_FACES_MASK: u32 = 0b11_1111;

/// Layers of the shared probe depth image: per-face passes run one after
/// another and share one; the single-pass strategies need one per face.
pub fn depth_layers(strategy: Strategy) -> u32 {
    if strategy == Strategy::PerFace {
        1
    } else {
        6
    }
}

/// One cube image of a probe.
pub struct ProbeSlot {
    pub image: Image,
    /// The cube view mirrors sample.
    pub cube_view: vk::ImageView,
    /// Per-face: one framebuffer per face, +X..-Z; single-pass strategies: one.
    pub framebuffers: Vec<Framebuffer>,
}

impl ProbeSlot {
    /// A cube image and its framebuffers (one per face for per-face rendering,
    /// one six-layer one otherwise), sharing `depth_view`.
    fn new(
        device: &Arc<Device>,
        strategy: Strategy,
        render_pass: &RenderPass,
        depth_view: vk::ImageView,
        size: u32,
        label: &str,
    ) -> Result<ProbeSlot> {
        let mut image = Image::new(
            device,
            label,
            ImageDesc::cube(PROBE_FORMAT, size).usage(
                vk::ImageUsageFlags::COLOR_ATTACHMENT
                    | vk::ImageUsageFlags::SAMPLED
                    | vk::ImageUsageFlags::TRANSFER_SRC,
            ),
        )?;
        let cube_view = image.view(&format!("{label} cube"), vk::ImageViewType::CUBE, 0, 6)?;
        let extent = vk::Extent2D {
            width: size,
            height: size,
        };
        let mut framebuffers = Vec::new();
        match strategy {
            Strategy::PerFace => {
                for face in CubeFace::ALL {
                    let face_label = format!("{label} face {}", face.label());
                    let view = image.view(&face_label, vk::ImageViewType::TYPE_2D, face.layer(), 1)?;
                    framebuffers.push(Framebuffer::new(
                        device,
                        &face_label,
                        render_pass,
                        &[view, depth_view],
                        extent,
                        1,
                    )?);
                }
            }
            Strategy::Multiview | Strategy::Layered => {
                let view = image.view(&format!("{label} faces"), vk::ImageViewType::TYPE_2D_ARRAY, 0, 6)?;
                let layers = if strategy == Strategy::Layered { 6 } else { 1 };
                framebuffers.push(Framebuffer::new(
                    device,
                    label,
                    render_pass,
                    &[view, depth_view],
                    extent,
                    layers,
                )?);
            }
        }
        Ok(ProbeSlot {
            image,
            cube_view,
            framebuffers,
        })
    }
}

pub struct ProbeCube {
    pub name: String,
    pub slots: Vec<ProbeSlot>,
}

pub struct ProbeTargets {
    pub strategy: Strategy,
    pub size: u32,
    pub render_pass: RenderPass,
    pub cubes: Vec<ProbeCube>,
    /// A 1x1 black cube bound in every probe slot that holds no probe yet.
    pub placeholder: Texture,
    /// None when there is no probe (no bounce, no mirror, or lookup "trace").
    _depth: Option<Image>,
}

impl ProbeTargets {
    /// `names` are the reflectors' names, one probe each, with `slots` cube
    /// images apiece.
    pub fn new(
        device: &Arc<Device>,
        strategy: Strategy,
        size: u32,
        names: &[String],
        slots: usize,
    ) -> Result<ProbeTargets> {
        let view_mask = if strategy == Strategy::Multiview {
            ALL_FACES_MASK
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
        let depth_layers = depth_layers(strategy);
        let black = [0u8, 0, 0, 255];
        let placeholder = upload_textures(device, &[Upload::solid("probe placeholder (black cube)", &black, 6)])?
            .pop()
            .expect("one texture per upload");
        if names.is_empty() {
            return Ok(ProbeTargets {
                strategy,
                size,
                render_pass,
                cubes: Vec::new(),
                placeholder,
                _depth: None,
            });
        }
        let mut depth = Image::new(
            device,
            "probe depth (shared by every probe)",
            ImageDesc {
                layers: depth_layers,
                ..ImageDesc::d2(DEPTH_FORMAT, size, size).usage(vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT)
            },
        )?;
        let depth_view = if depth_layers == 1 {
            depth.view("probe depth", vk::ImageViewType::TYPE_2D, 0, 1)?
        } else {
            depth.view("probe depth layers", vk::ImageViewType::TYPE_2D_ARRAY, 0, 6)?
        };
        let mut cubes = Vec::with_capacity(names.len());
        for name in names {
            let slots = (0..slots)
                .map(|slot| {
                    ProbeSlot::new(
                        device,
                        strategy,
                        &render_pass,
                        depth_view,
                        size,
                        &format!("probe {name} slot {slot}"),
                    )
                })
                .collect::<Result<Vec<_>>>()?;
            cubes.push(ProbeCube {
                name: name.clone(),
                slots,
            });
        }
        Ok(ProbeTargets {
            strategy,
            size,
            render_pass,
            cubes,
            placeholder,
            _depth: Some(depth),
        })
    }

    /// Records all six faces of `render.probe` into `render.write_slot`: views
    /// `first_view`..+6 (+X..-Z) drawing `calls`.
    pub fn record(
        &self,
        cmd: &Cmd<'_>,
        render: &ProbeRender,
        first_view: u32,
        calls: &[DrawCall],
        inputs: &ViewInputs<'_>,
    ) {
        let cube = &self.cubes[render.probe];
        let view = |name: &str, fb: &Framebuffer, first: u32, instances: u32| {
            let target = ViewTarget {
                name,
                render_pass: &self.render_pass,
                framebuffer: fb,
                flip_y: false,
            };
            record_view(cmd, &target, inputs, first, calls, instances);
        };
        let fbs = &cube.slots[render.write_slot].framebuffers;
        match self.strategy {
            Strategy::PerFace => {
                for (f, fb) in fbs.iter().enumerate() {
                    let name = format!("probe {} face {}", cube.name, CubeFace::ALL[f].label());
                    view(&name, fb, first_view + f as u32, 1);
                }
            }
            // The vertex shader adds the face to the view index (gl_ViewIndex).
            Strategy::Multiview => view(&format!("probe {} (multiview)", cube.name), &fbs[0], first_view, 1),
            // Six instances of every draw, one per layer (gl_InstanceIndex).
            Strategy::Layered => view(&format!("probe {} (layered)", cube.name), &fbs[0], first_view, 6),
        }
    }

    /// Reads slot `slot` of probe `index` back: six faces of RGBA f32, rows from
    /// the face image's first row, as `texture(samplerCube, dir)` sees them.
    /// Waits for the GPU: a measurement and test path, not a fast one.
    pub fn read_back(&self, device: &Arc<Device>, index: usize, slot: usize) -> Result<Vec<Vec<f32>>> {
        let cube = &self.cubes[index].slots[slot];
        let texels = (self.size * self.size) as usize;
        let bytes = texels as u64 * texel_bytes(PROBE_FORMAT) * 6;
        let buffer = Buffer::new(
            device,
            "probe read-back",
            bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        device.submit_and_wait("read probe", |cmd| {
            let range = cube.image.all();
            cmd.image_barrier(&cube.image, range, SHADER_READ, TRANSFER_SRC);
            cmd.copy_image_to_buffer(&cube.image, 6, &buffer);
            cmd.image_barrier(&cube.image, range, TRANSFER_SRC, SHADER_READ);
            cmd.host_read_barrier();
            Ok(())
        })?;
        let halves: Vec<u16> = bytemuck::pod_collect_to_vec(buffer.mapped());
        let floats: Vec<f32> = halves.iter().map(|&h| half_to_f32(h)).collect();
        Ok(floats.chunks_exact(texels * 4).map(<[f32]>::to_vec).collect())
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
