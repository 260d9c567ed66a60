//! Lookup "hybrid": each probe face's distances from the probe centre in
//! their own image, with a min/max pyramid the mirror shader marches through.
//!
//! The image is R32F, a 2D array with a layer per (slot, probe, face) for the
//! minima and as many again for the maxima, and every mip level of
//! `cube_size` (level 0 is cube_size texels square; a probe at level L of
//! `cube_size = "auto"` fills level L and the levels above it). R32F and not
//! R16F: distances span the scene's whole range, and half floats keep 11
//! bits, a relative step of 1/2048, which at a wall 10 units away is 5 mm of
//! depth error, visible as false crossings at grazing angles; 32-bit floats
//! keep 24 bits whatever the scene's scale. The sky (nothing rendered) is
//! +inf.
//!
//! After a probe's faces are rendered, a compute pass turns each face's depth
//! (reversed Z) into the distance along its texel's ray; another builds the
//! pyramid, each texel of level k+1 the min (max) of its four texels at k and
//! their neighbours (a 4x4 block: the shader interpolates between texel
//! centres, so the surface in a texel's cone reaches half a texel beyond).
//! The image stays in GENERAL: compute writes it, the mirror shader reads it
//! with texelFetch (no filtering: the march needs the stored value).

use crate::error::Result;
use crate::gpu_scene::bindings::{BINDING_DEPTH, BINDING_LEVEL_DST, BINDING_LEVEL_SRC, DISTANCE_LOCAL_SIZE};
use crate::gpu_scene::camera::DepthRange;
use crate::render::frame::layout::first_layer;
use crate::vk::image::ImageState;
use crate::vk::pipeline::{Pipeline, PipelineLayout, ShaderModule};
use crate::vk::{Binding, Cmd, DescriptorPool, DescriptorSetLayout, Device, Image, ImageDesc, Sampler, SetWriter};
use ash::vk;
use bytemuck::{Pod, Zeroable};
use std::sync::Arc;

pub const DISTANCE_FORMAT: vk::Format = vk::Format::R32_SFLOAT;

/// The probe depth image as the conversion reads it.
const DEPTH_READ: ImageState = (
    vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL,
    vk::PipelineStageFlags::COMPUTE_SHADER,
    vk::AccessFlags::SHADER_READ,
);
/// The probe depth image as a render pass left it: cleared (early tests)
/// and written by early or late tests.
const DEPTH_WRITTEN: ImageState = (
    vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
    vk::PipelineStageFlags::from_raw(
        vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS.as_raw() | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS.as_raw(),
    ),
    vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
);
/// The probe depth image as the next render pass clears and tests it.
const DEPTH_NEXT: ImageState = (
    vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
    vk::PipelineStageFlags::from_raw(
        vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS.as_raw() | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS.as_raw(),
    ),
    vk::AccessFlags::from_raw(
        vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ.as_raw()
            | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE.as_raw(),
    ),
);

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Push {
    /// Conversion: depth layer, min layer, max layer offset, side.
    /// Pyramid: first min layer, max layer offset, side written, side read.
    layers: [i32; 4],
    /// Conversion: the projection's depth constants a, b (view depth = b / (d + a)).
    depth: [f32; 4],
}
const _: () = assert!(size_of::<Push>() == 32);

pub struct DistancePyramid {
    pub image: Image,
    /// Every layer and level, for the mirror shader.
    pub sampled: vk::ImageView,
    /// Layers before the maxima start.
    pub max_offset: u32,
    levels: u32,
    layout: PipelineLayout,
    convert: Pipeline,
    reduce: Pipeline,
    /// Per level k: depth, level k - 1 (k = 0: itself) and level k.
    sets: Vec<vk::DescriptorSet>,
    _pool: DescriptorPool,
    _set_layout: DescriptorSetLayout,
    _depth_sampler: Sampler,
}

/// Mip levels of a `size` square down to 1x1.
pub fn full_levels(size: u32) -> u32 {
    32 - size.max(1).leading_zeros()
}

impl DistancePyramid {
    /// For `cubes` cubes of `size` (a power of two: each texel of a level is
    /// exactly four of the level below), reading depth through `depth_view`.
    pub fn new(device: &Arc<Device>, size: u32, cubes: u32, depth_view: vk::ImageView) -> Result<DistancePyramid> {
        let levels = full_levels(size);
        let max_offset = cubes * 6;
        let mut image = Image::new(
            device,
            "probe distances (min, max pyramids)",
            ImageDesc {
                layers: 2 * max_offset,
                ..ImageDesc::d2(DISTANCE_FORMAT, size, size).mips(levels).usage(
                    vk::ImageUsageFlags::STORAGE
                        | vk::ImageUsageFlags::SAMPLED
                        | vk::ImageUsageFlags::TRANSFER_DST
                        | vk::ImageUsageFlags::TRANSFER_SRC,
                )
            },
        )?;
        let all_layers = 0..2 * max_offset;
        let sampled = image.view_levels(
            "probe distances",
            vk::ImageViewType::TYPE_2D_ARRAY,
            all_layers.clone(),
            0..levels,
        )?;
        let level_views = (0..levels)
            .map(|k| {
                image.view_levels(
                    &format!("probe distances level {k}"),
                    vk::ImageViewType::TYPE_2D_ARRAY,
                    all_layers.clone(),
                    k..k + 1,
                )
            })
            .collect::<Result<Vec<_>>>()?;
        let compute = vk::ShaderStageFlags::COMPUTE;
        let set_layout = DescriptorSetLayout::new(
            device,
            "probe distance set",
            &[
                Binding::new(BINDING_DEPTH, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, 1, compute),
                Binding::new(BINDING_LEVEL_SRC, vk::DescriptorType::STORAGE_IMAGE, 1, compute),
                Binding::new(BINDING_LEVEL_DST, vk::DescriptorType::STORAGE_IMAGE, 1, compute),
            ],
        )?;
        let layout = PipelineLayout::with_push_stages(
            device,
            "probe distance layout",
            &[&set_layout],
            size_of::<Push>() as u32,
            compute,
        )?;
        let convert = Pipeline::compute(
            device,
            "probe depth to distance",
            &ShaderModule::new(device, "probe_distance.comp")?,
            &layout,
        )?;
        let reduce = Pipeline::compute(
            device,
            "probe distance pyramid",
            &ShaderModule::new(device, "distance_pyramid.comp")?,
            &layout,
        )?;
        let (pool, mut sets) = DescriptorPool::with_sets(device, "probe distance sets", &[(&set_layout, levels)])?;
        let sets = sets.remove(0);
        // Fetches and gathers only; D32 need not support linear filtering.
        let depth_sampler = Sampler::nearest(device, "probe depth")?;
        for (k, set) in sets.iter().enumerate() {
            SetWriter::new(*set)
                .image_in(
                    BINDING_DEPTH,
                    depth_view,
                    &depth_sampler,
                    vk::ImageLayout::DEPTH_STENCIL_READ_ONLY_OPTIMAL,
                )
                .storage_image(BINDING_LEVEL_SRC, level_views[k.saturating_sub(1)])
                .storage_image(BINDING_LEVEL_DST, level_views[k])
                .write(device);
        }
        // Everything starts as sky.
        super::images::clear_to_general(device, &image, "clear probe distances", [f32::INFINITY; 4])?;
        Ok(DistancePyramid {
            image,
            sampled,
            max_offset,
            levels,
            layout,
            convert,
            reduce,
            sets,
            _pool: pool,
            _set_layout: set_layout,
            _depth_sampler: depth_sampler,
        })
    }

    /// After a render pass wrote faces `faces` of `cube` at mip `level` into
    /// the probe depth image (`depth` its image, face f in layer
    /// `depth_layer(f)`): their distances into the pyramid's base level.
    pub fn convert(
        &self,
        cmd: &Cmd<'_>,
        depth: &Image,
        depth_layer: impl Fn(usize) -> u32,
        (cube, faces, level): (u32, u8, u32),
        range: DepthRange,
    ) {
        cmd.begin_label("probe depth to distance");
        let depth_range = depth.all();
        // The probe pass's depth writes before these reads, as a layout
        // change (the pass list leaves the depth image's hazards to these two
        // transitions; those of the distances it derives).
        cmd.image_barrier(depth, depth_range, DEPTH_WRITTEN, DEPTH_READ);
        let bind = vk::PipelineBindPoint::COMPUTE;
        cmd.bind_pipeline(bind, &self.convert);
        cmd.bind_sets(bind, &self.layout, 0, &[self.sets[level as usize]], &[]);
        let side = (self.image.desc.width >> level).max(1);
        let (n, f) = (range.near, range.far);
        let (a, b) = (n / (f - n), n * f / (f - n));
        for face in (0..6).filter(|f| faces & (1 << f) != 0) {
            let push = Push {
                layers: [
                    depth_layer(face) as i32,
                    (first_layer(cube as usize) + face as u32) as i32,
                    self.max_offset as i32,
                    side as i32,
                ],
                depth: [a as f32, b as f32, smooth_tolerance(side), 0.0],
            };
            cmd.push_constants(&self.layout, vk::ShaderStageFlags::COMPUTE, bytemuck::bytes_of(&push));
            let groups = side.div_ceil(DISTANCE_LOCAL_SIZE);
            cmd.dispatch(groups, groups, 1);
        }
        // The next pass clears and writes the depth image this one read.
        cmd.image_barrier(depth, depth_range, DEPTH_READ, DEPTH_NEXT);
        cmd.end_label();
    }

    /// Builds the levels above `level` for the six faces of `cube` (the pass
    /// list orders it after the conversion and before what reads it).
    pub fn build_pyramid(&self, cmd: &Cmd<'_>, cube: u32, level: u32) {
        cmd.begin_label("probe distance pyramid");
        let bind = vk::PipelineBindPoint::COMPUTE;
        cmd.bind_pipeline(bind, &self.reduce);
        let compute_rw = (
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::AccessFlags::SHADER_WRITE | vk::AccessFlags::SHADER_READ,
        );
        for k in level + 1..self.levels {
            // Level k - 1 written by the step before, inside this pass.
            if k > level + 1 {
                cmd.memory_barrier(compute_rw, compute_rw);
            }
            cmd.bind_sets(bind, &self.layout, 0, &[self.sets[k as usize]], &[]);
            let side = (self.image.desc.width >> k).max(1);
            let push = Push {
                layers: [
                    first_layer(cube as usize) as i32,
                    self.max_offset as i32,
                    side as i32,
                    (side * 2) as i32,
                ],
                depth: [0.0; 4],
            };
            cmd.push_constants(&self.layout, vk::ShaderStageFlags::COMPUTE, bytemuck::bytes_of(&push));
            let groups = side.div_ceil(DISTANCE_LOCAL_SIZE);
            cmd.dispatch(groups, groups, 6);
        }
        cmd.end_label();
    }
}

/// How far (relative to the inverse depth) a texel may lie from the line
/// its neighbours predict and still be on one surface with them
/// (`glsl/probe_distance.comp`), in texel angles: where a crease (a box on
/// the floor) passes, the interpolated surface then cuts the corner by at
/// most half that. Measured at 160x120, ssaa 4, cube 128 (in-mirror PSNR /
/// share of mirror pixels traced): room 37.0 dB at 0.5 and at 2 texels
/// (10.4% / 9.3% traced), 36.9 dB at 8 (9.1%); default 37.8, 37.9, 37.9 dB
/// (7.1%, 6.5%, 6.4%); two_mirrors 38.4 dB at each (2.1%, 1.9%, 1.9%).
pub const SMOOTH_TEXELS: f32 = 2.0;

/// [`SMOOTH_TEXELS`] relative to the inverse depth, for faces of `side` texels.
pub fn smooth_tolerance(side: u32) -> f32 {
    SMOOTH_TEXELS * 2.0 / side as f32
}

impl DistancePyramid {
    /// Reads the six faces of `cube` at mip `level` back, min (`max` false)
    /// or max pyramid, rows from the face image's first. Waits for the GPU.
    pub fn read_back(&self, cube: u32, level: u32, max: bool) -> Result<Vec<Vec<f32>>> {
        let side = (self.image.desc.width >> level).max(1);
        let texels = (side * side) as usize;
        let first = first_layer(cube as usize) + if max { self.max_offset } else { 0 };
        let general = (
            vk::ImageLayout::GENERAL,
            vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::FRAGMENT_SHADER,
            vk::AccessFlags::SHADER_WRITE | vk::AccessFlags::SHADER_READ,
        );
        let bytes = self.image.read_layers(first..first + 6, level, general)?;
        let all: Vec<f32> = bytemuck::pod_collect_to_vec(&bytes);
        Ok(all.chunks_exact(texels).map(<[f32]>::to_vec).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::full_levels;

    #[test]
    fn a_pyramid_goes_down_to_one_texel() {
        assert_eq!(full_levels(1), 1);
        assert_eq!(full_levels(2), 2);
        assert_eq!(full_levels(128), 8);
        assert_eq!(full_levels(256), 9);
    }
}
