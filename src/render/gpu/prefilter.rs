//! Rough mirrors: each probe's cube prefiltered for GGX roughness, and the
//! split-sum DFG table (Karis 2013, "Real Shading in Unreal Engine 4").
//!
//! The filtered image mirrors the probe array (the cubes of its `ProbeLayout`)
//! with `levels` mips: level l holds roughness l / (levels - 1), level 0 the
//! probe itself. A mirror of roughness r samples it at lod r * (levels - 1),
//! blending the two bands around r. Each level is filtered from the one
//! before with the part of the lobe that is left (alpha^2 minus the previous
//! alpha^2: variances of the lobes add), so a wide lobe is gathered from an
//! already blurred, smaller level and 32 samples a texel suffice. The image
//! stays in GENERAL: compute writes it, the mirror shaders sample it.
//!
//! The filter runs after a round renders a probe whose mirror is rough, and
//! only then: a probe the plan skips keeps its filtered levels too.

use super::images::{clear_to_general, slot_views, SlotView};
use super::probe::PROBE_FORMAT;
use crate::error::Result;
use crate::gpu_scene::bindings::{BINDING_FILTER_DST, BINDING_FILTER_SRC, DFG_SIZE};
use crate::gpu_scene::camera::level_size;
use crate::render::brdf::dfg;
use crate::render::frame::layout::ProbeLayout;
use crate::vk::pipeline::{Pipeline, PipelineLayout, ShaderModule};
use crate::vk::{
    Binding, Buffer, Cmd, DescriptorPool, DescriptorSetLayout, Device, Image, ImageDesc, Sampler, SetWriter,
};
use ash::vk;
use bytemuck::{Pod, Zeroable};
use std::sync::Arc;

/// Most roughness bands (mip levels) a probe is filtered into; fewer when
/// the cube is small (the last level keeps 8 texels a side).
pub const MAX_LEVELS: u32 = 6;
/// Samples a texel of each level past the first.
const SAMPLES: i32 = 32;

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Push {
    /// Cube, side written, samples, unused.
    p: [i32; 4],
    /// The lobe's alpha (0: a copy), the source level.
    f: [f32; 4],
}
const _: () = assert!(size_of::<Push>() == 32);

/// Mip levels of the filtered cubes for probes of `size`.
pub fn levels_for(size: u32) -> u32 {
    let down_to_8 = (32 - size.max(1).leading_zeros()).saturating_sub(3).max(1);
    down_to_8.min(MAX_LEVELS)
}

pub struct Prefilter {
    pub image: Image,
    /// Per slot, the cube-array view of its cubes, every level.
    slot_views: Vec<vk::ImageView>,
    pub levels: u32,
    size: u32,
    /// The probe array's layout, which the filtered image mirrors.
    cubes: ProbeLayout,
    layout: PipelineLayout,
    pipeline: Pipeline,
    /// Per level: its source (level 0: the probes; else the level before) and itself.
    sets: Vec<vk::DescriptorSet>,
    _pool: DescriptorPool,
    _set_layout: DescriptorSetLayout,
}

impl Prefilter {
    /// For probes of `size` laid out as `cubes` says, reading the probes
    /// through `probe_cubes` (every cube of the probe array, in
    /// SHADER_READ_ONLY_OPTIMAL).
    pub fn new(
        device: &Arc<Device>,
        (size, cubes): (u32, ProbeLayout),
        probe_cubes: vk::ImageView,
        probe_sampler: &Sampler,
    ) -> Result<Prefilter> {
        let levels = levels_for(size);
        let layers = cubes.cube_layers();
        let mut image = Image::new(
            device,
            "prefiltered probes",
            ImageDesc {
                layers,
                cube: true,
                ..ImageDesc::d2(PROBE_FORMAT, size, size).mips(levels).usage(
                    vk::ImageUsageFlags::STORAGE
                        | vk::ImageUsageFlags::SAMPLED
                        | vk::ImageUsageFlags::TRANSFER_DST
                        // `read_back`: tests and measurements.
                        | vk::ImageUsageFlags::TRANSFER_SRC,
                )
            },
        )?;
        let slot_views = slot_views(&mut image, cubes, SlotView::Cubes, "prefiltered probes")?;
        let storage: Vec<vk::ImageView> = (0..levels)
            .map(|l| {
                image.view_levels(
                    &format!("prefiltered level {l}"),
                    vk::ImageViewType::TYPE_2D_ARRAY,
                    0..layers,
                    l..l + 1,
                )
            })
            .collect::<Result<_>>()?;
        let sources: Vec<vk::ImageView> = (0..levels.saturating_sub(1))
            .map(|l| {
                image.view_levels(
                    &format!("prefiltered level {l} as a source"),
                    vk::ImageViewType::CUBE_ARRAY,
                    0..layers,
                    l..l + 1,
                )
            })
            .collect::<Result<_>>()?;
        let compute = vk::ShaderStageFlags::COMPUTE;
        let set_layout = DescriptorSetLayout::new(
            device,
            "prefilter set",
            &[
                Binding::new(
                    BINDING_FILTER_SRC,
                    vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                    1,
                    compute,
                ),
                Binding::new(BINDING_FILTER_DST, vk::DescriptorType::STORAGE_IMAGE, 1, compute),
            ],
        )?;
        let layout = PipelineLayout::with_push_stages(
            device,
            "prefilter layout",
            &[&set_layout],
            size_of::<Push>() as u32,
            compute,
        )?;
        let pipeline = Pipeline::compute(
            device,
            "prefilter probes",
            &ShaderModule::new(device, "probe_filter.comp")?,
            &layout,
        )?;
        let (pool, mut sets) = DescriptorPool::with_sets(device, "prefilter sets", &[(&set_layout, levels)])?;
        let sets = sets.remove(0);
        for (l, set) in sets.iter().enumerate() {
            let (view, layout) = if l == 0 {
                (probe_cubes, vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL)
            } else {
                (sources[l - 1], vk::ImageLayout::GENERAL)
            };
            SetWriter::new(*set)
                .image_in(BINDING_FILTER_SRC, view, probe_sampler, layout)
                .storage_image(BINDING_FILTER_DST, storage[l])
                .write(device);
        }
        // Black until a probe is first filtered.
        clear_to_general(device, &image, "clear prefiltered probes", [0.0; 4])?;
        Ok(Prefilter {
            image,
            slot_views,
            levels,
            size,
            cubes,
            layout,
            pipeline,
            sets,
            _pool: pool,
            _set_layout: set_layout,
        })
    }

    /// The cube-array view of `slot`'s filtered cubes.
    /// Reads level `level` of probe `probe`'s filtered cube in `slot` back:
    /// six faces of RGBA f32. Waits for the GPU: a test and measurement path.
    pub fn read_back(&self, (slot, probe): (usize, usize), level: u32) -> Result<Vec<Vec<f32>>> {
        let first = (self.cubes.index(slot, probe) * 6) as u32;
        let general = (
            vk::ImageLayout::GENERAL,
            vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::FRAGMENT_SHADER,
            vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
        );
        let bytes = self.image.read_layers(first..first + 6, level, general)?;
        let halves: Vec<u16> = bytemuck::pod_collect_to_vec(&bytes);
        let floats: Vec<f32> = halves.iter().map(|&h| super::probe::half_to_f32(h)).collect();
        let side = level_size(self.size, level) as usize;
        Ok(floats.chunks_exact(side * side * 4).map(<[f32]>::to_vec).collect())
    }

    pub fn slot_view(&self, slot: usize) -> vk::ImageView {
        self.slot_views[slot]
    }

    /// Records the filtering of probe `probe`'s cube in `slot`, just rendered
    /// (`Op::Prefilter`), every level, labelled `name`. What it waits for and
    /// what waits for it are the pass list's dependencies.
    pub fn record(&self, cmd: &Cmd<'_>, (slot, probe): (usize, usize), name: &str) {
        let cube = self.cubes.index(slot, probe) as i32;
        cmd.begin_label(name);
        cmd.bind_pipeline(vk::PipelineBindPoint::COMPUTE, &self.pipeline);
        for l in 0..self.levels {
            let band = |k: u32| k as f32 / (self.levels - 1).max(1) as f32;
            // alpha = roughness^2; the lobe left after the previous level's.
            let (a, before) = (band(l).powi(2), if l == 0 { 0.0 } else { band(l - 1).powi(2) });
            let alpha = (a * a - before * before).max(0.0).sqrt();
            let side = level_size(self.size, l);
            let push = Push {
                p: [cube, side as i32, if l == 0 { 1 } else { SAMPLES }, 0],
                f: [alpha, 0.0, 0.0, 0.0],
            };
            cmd.bind_sets(
                vk::PipelineBindPoint::COMPUTE,
                &self.layout,
                0,
                &[self.sets[l as usize]],
                &[],
            );
            cmd.push_constants(&self.layout, vk::ShaderStageFlags::COMPUTE, bytemuck::bytes_of(&push));
            cmd.dispatch(side.div_ceil(8), side.div_ceil(8), 6);
            // Level l is the next level's source (inside the pass).
            if l + 1 < self.levels {
                cmd.memory_barrier(
                    (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_WRITE),
                    (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_READ),
                );
            }
        }
        cmd.end_label();
    }
}

/// The DFG table, `DFG_SIZE` x `DFG_SIZE` (A, B) pairs, row r for roughness
/// r / (size - 1), column c for cos_v (c + 0.5) / size, as a storage buffer.
/// The table is the same for every renderer: it is computed once a process
/// (the viewer makes a renderer at every change of technique).
pub fn dfg_buffer(device: &Arc<Device>) -> Result<Buffer> {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let n = DFG_SIZE as usize;
        let mut table = Vec::with_capacity(n * n * 2);
        for r in 0..n {
            for c in 0..n {
                let (a, b) = dfg((c as f64 + 0.5) / n as f64, r as f64 / (n - 1) as f64);
                table.extend([a as f32, b as f32]);
            }
        }
        table
    });
    Buffer::with_data(
        device,
        "DFG table",
        bytemuck::cast_slice(table),
        vk::BufferUsageFlags::STORAGE_BUFFER,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_stop_at_eight_texels_and_at_six() {
        assert_eq!(levels_for(256), 6);
        assert_eq!(levels_for(64), 4);
        assert_eq!(levels_for(16), 2);
        assert_eq!(levels_for(8), 1);
        assert_eq!(levels_for(4), 1);
    }
}
