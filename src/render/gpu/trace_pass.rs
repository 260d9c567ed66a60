//! Lookup "hybrid"'s march and trace passes. The main pass appends each
//! mirror ray to the frame's march list (`RayList`, `glsl/include/rays.glsl`:
//! the mirror point, direction, draw, weight and pixel); the march pass
//! (`glsl/march_rays.comp`) marches each through its probe's distance
//! pyramid, writes what the probe answers into its pixel of the main colour,
//! and appends the rays the probe cannot answer to the ray list (origin,
//! direction, reflections left, weight and pixel); the trace pass
//! (`glsl/trace_rays.comp`) traces that list and writes each ray's weighted
//! radiance into its pixel. Each pass is dispatched indirectly by its list's
//! own group count. A pixel holds at most one entry of each list, so each
//! pass is also its resolve: no two rays write one pixel.
//!
//! Marching in a compute pass rather than in the main pass's fragment shader
//! keeps every SIMD lane of the device busy: a mirror's small triangles
//! cover a few pixels each, and a fragment shader's lanes outside them idle
//! through the march. The trace pass's cost follows the rays traced, not the
//! fragments near one.

use super::main_pass::MainTarget;
use crate::error::Result;
use crate::gpu_scene::bindings::{
    BINDING_MARCHES, BINDING_RAYS, BINDING_TRACE_TARGET, SET_MARCH_TARGET, SET_SCENE, SET_TECHNIQUE,
};
use crate::vk::pipeline::{Pipeline, PipelineLayout, ShaderModule};
use crate::vk::{Binding, Buffer, Cmd, DescriptorPool, DescriptorSetLayout, Device, SetWriter};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Bytes of the list's header: the count, then the indirect dispatch's
/// group counts.
const HEADER_BYTES: u64 = 16;
/// Bytes of one ray (`struct Ray` in glsl/include/rays.glsl).
const RAY_BYTES: u64 = 48;
/// Bytes of one mirror ray of the march list (`struct MarchRay`).
const MARCH_RAY_BYTES: u64 = 64;
/// Most rays a list holds. Whoever appends one adds 8 (index + 1) to the
/// pixel's alpha flag, which a float keeps exactly up to 2^24; past the
/// march list's end a fragment marches its ray itself, past the ray list's
/// the ray is traced where it was found.
pub const MAX_RAYS: u32 = 1 << 20;

/// One ray as the list holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ListedRay {
    pub origin: [f32; 3],
    pub direction: [f32; 3],
    pub reflections_left: i32,
    /// The main pass's flag for the pixel (3 + why, `LookupCounts::hybrid_why`).
    pub flag: f32,
    pub pixel: (u32, u32),
    pub weight: [f32; 3],
}

/// One mirror ray as the march list holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ListedMarch {
    pub origin: [f32; 3],
    pub direction: [f32; 3],
    /// The draw whose fragment listed it.
    pub draw: u32,
    pub pixel: (u32, u32),
    pub weight: [f32; 3],
}

/// A frame's ray list (or its march list): host-visible, so the frame's
/// report reads its count (and tests its rays) once the frame is done.
pub struct RayList {
    pub buffer: Buffer,
    pub capacity: u32,
    /// Bytes of one entry: `RAY_BYTES` or `MARCH_RAY_BYTES`.
    stride: u64,
}

impl RayList {
    /// A ray list for a main pass of `pixels` pixels (one ray each; overdraw
    /// may list more, and a ray past the end is traced where it was found).
    pub fn new(device: &Arc<Device>, name: &str, pixels: u64) -> Result<RayList> {
        RayList::with_stride(device, name, pixels, RAY_BYTES)
    }

    /// A march list for a main pass of `pixels` pixels (past its end a
    /// fragment marches its ray in place).
    pub fn march_list(device: &Arc<Device>, name: &str, pixels: u64) -> Result<RayList> {
        RayList::with_stride(device, name, pixels, MARCH_RAY_BYTES)
    }

    fn with_stride(device: &Arc<Device>, name: &str, pixels: u64, stride: u64) -> Result<RayList> {
        let capacity = pixels.min(MAX_RAYS as u64) as u32;
        let buffer = Buffer::new(
            device,
            name,
            HEADER_BYTES + capacity as u64 * stride,
            vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::INDIRECT_BUFFER
                | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        Ok(RayList {
            buffer,
            capacity,
            stride,
        })
    }

    /// Empties the list: no rays, no groups (one row and layer of them).
    /// `FrameRays::record_clear` makes it visible.
    fn record_empty(&self, cmd: &Cmd<'_>) {
        cmd.update_buffer(&self.buffer, 0, bytemuck::cast_slice(&[0u32, 0, 1, 1]));
    }

    /// How many rays the last finished frame appended (some may have been
    /// covered by a nearer fragment after, and not traced), and how many of
    /// them the list held.
    pub fn count(&self) -> (u32, u32) {
        let header: &[u32] = bytemuck::cast_slice(&self.buffer.mapped()[..HEADER_BYTES as usize]);
        (header[0], header[0].min(self.capacity))
    }

    /// The rays a march list holds, in the order they were appended.
    pub fn listed_marches(&self) -> Vec<ListedMarch> {
        assert_eq!(self.stride, MARCH_RAY_BYTES, "not a march list");
        self.words()
            .chunks_exact(16)
            .map(|w| {
                let f = |i: usize| f32::from_bits(w[i]);
                ListedMarch {
                    origin: [f(0), f(1), f(2)],
                    draw: w[3],
                    direction: [f(4), f(5), f(6)],
                    pixel: (w[12] & 0xffff, w[12] >> 16),
                    weight: [f(13), f(14), f(15)],
                }
            })
            .collect()
    }

    /// The words of the entries the list holds.
    fn words(&self) -> &[u32] {
        let (_, held) = self.count();
        let bytes = &self.buffer.mapped()[HEADER_BYTES as usize..];
        bytemuck::cast_slice(&bytes[..held as usize * self.stride as usize])
    }

    /// The rays a ray list (not a march list) holds, in the order they were
    /// appended.
    pub fn rays(&self) -> Vec<ListedRay> {
        assert_eq!(self.stride, RAY_BYTES, "not a ray list");
        self.words()
            .chunks_exact(12)
            .map(|w| {
                let f = |i: usize| f32::from_bits(w[i]);
                ListedRay {
                    origin: [f(0), f(1), f(2)],
                    reflections_left: w[3] as i32,
                    direction: [f(4), f(5), f(6)],
                    flag: f(7),
                    pixel: (w[8] & 0xffff, w[8] >> 16),
                    weight: [f(9), f(10), f(11)],
                }
            })
            .collect()
    }
}

/// A frame's two lists: the main pass's mirror rays for the march pass, and
/// the rays the march pass leaves for the trace pass.
pub struct FrameRays {
    pub marches: RayList,
    pub rays: RayList,
}

impl FrameRays {
    /// Both lists for a main pass of `pixels` pixels, named `names` (the
    /// march list's, the ray list's).
    pub fn new(device: &Arc<Device>, names: [&str; 2], pixels: u64) -> Result<FrameRays> {
        Ok(FrameRays {
            marches: RayList::march_list(device, names[0], pixels)?,
            rays: RayList::new(device, names[1], pixels)?,
        })
    }

    /// Empties both before the main pass appends to them, visible to its
    /// fragment shaders. The march and trace passes' reads come after the
    /// main pass's by the pass list's barriers, which chain after this one.
    pub fn record_clear(&self, cmd: &Cmd<'_>) {
        self.marches.record_empty(cmd);
        self.rays.record_empty(cmd);
        cmd.memory_barrier(
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE),
            (
                vk::PipelineStageFlags::FRAGMENT_SHADER,
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
            ),
        );
    }
}

/// The march and trace passes' pipelines, and their set (the main colour as
/// a storage image).
pub struct RayPasses {
    /// Both passes': sets 0 (the lists), 1 (the rasterizer's) and their own.
    layout: PipelineLayout,
    pipeline: Pipeline,
    march_pipeline: Pipeline,
    set: vk::DescriptorSet,
    _pool: DescriptorPool,
    _set_layout: DescriptorSetLayout,
}

impl RayPasses {
    /// Marches and traces with `set_layouts` (set 0, which binds both lists,
    /// and set 1, the draws and probes the march reads) into `main`'s colour.
    /// `self_trace`: the march follows a mirror's rays through its own mesh
    /// first (the scene has such a mirror, and set 1 its tree).
    pub fn new(
        device: &Arc<Device>,
        set_layouts: &[DescriptorSetLayout; 2],
        main: &MainTarget,
        self_trace: bool,
    ) -> Result<RayPasses> {
        let compute = vk::ShaderStageFlags::COMPUTE;
        let set_layout = DescriptorSetLayout::new(
            device,
            "trace pass set",
            &[Binding::new(
                BINDING_TRACE_TARGET,
                vk::DescriptorType::STORAGE_IMAGE,
                1,
                compute,
            )],
        )?;
        let [scene_layout, raster_layout] = set_layouts;
        // Sets in their numbers' order.
        const _: () = assert!(SET_SCENE == 0 && SET_TECHNIQUE == 1 && SET_MARCH_TARGET == 2);
        // One layout for both: the trace pass reads set 1's DFG table.
        let layout = PipelineLayout::with_push_stages(
            device,
            "march and trace pass layout",
            &[scene_layout, raster_layout, &set_layout],
            0,
            compute,
        )?;
        let suffix = if device.info.dynamic_indexing { "" } else { "_static" };
        let shader = |stem: &str| ShaderModule::new(device, &format!("{stem}{suffix}.comp"));
        let pipeline = Pipeline::compute(device, "trace pass", &shader("trace_rays")?, &layout)?;
        let march = if self_trace { "march_rays_self" } else { "march_rays" };
        let march_pipeline = Pipeline::compute(device, "march pass", &shader(march)?, &layout)?;
        let (pool, mut sets) = DescriptorPool::with_sets(device, "trace pass sets", &[(&set_layout, 1)])?;
        let set = sets.remove(0)[0];
        SetWriter::new(set)
            .storage_image(BINDING_TRACE_TARGET, main.color_view)
            .write(device);
        Ok(RayPasses {
            layout,
            pipeline,
            march_pipeline,
            set,
            _pool: pool,
            _set_layout: set_layout,
        })
    }

    /// Records the march of `marches` into `main`'s colour (`Op::March`),
    /// with `sets` (the frame's scene set, and the set of the probe slot the
    /// main pass sampled). The colour moves to GENERAL for this
    /// pass and the trace pass after it.
    pub fn record_march(&self, cmd: &Cmd<'_>, sets: [vk::DescriptorSet; 2], marches: &RayList, main: &MainTarget) {
        type A = vk::AccessFlags;
        let compute = (vk::PipelineStageFlags::COMPUTE_SHADER, A::SHADER_READ | A::SHADER_WRITE);
        let (layout, stage, _) = main.final_state();
        // After the render pass's final transition, which its outgoing
        // dependency orders before `stage` (the colour writes themselves
        // the pass list's barrier makes visible to this pass).
        cmd.image_barrier(
            main.color(),
            main.color().all(),
            (layout, stage, A::empty()),
            (vk::ImageLayout::GENERAL, compute.0, compute.1),
        );
        let bind = vk::PipelineBindPoint::COMPUTE;
        cmd.bind_pipeline(bind, &self.march_pipeline);
        cmd.bind_sets(bind, &self.layout, 0, &[sets[0], sets[1], self.set], &[]);
        cmd.dispatch_indirect(&marches.buffer, 4);
    }

    /// Records the trace of `rays` into `main`'s colour (`Op::Trace`; the
    /// march pass before it left the colour in GENERAL), then what the main
    /// pass leaves for the frame's end: the colour back in the layout its
    /// reader expects, and the read-back copy.
    /// `sets`: the frame's scene set and a set 1 (its DFG table).
    pub fn record(&self, cmd: &Cmd<'_>, sets: [vk::DescriptorSet; 2], rays: &RayList, main: &MainTarget) {
        type S = vk::PipelineStageFlags;
        type A = vk::AccessFlags;
        let (layout, stage, access) = main.final_state();
        let bind = vk::PipelineBindPoint::COMPUTE;
        cmd.bind_pipeline(bind, &self.pipeline);
        cmd.bind_sets(bind, &self.layout, 0, &[sets[0], sets[1], self.set], &[]);
        cmd.dispatch_indirect(&rays.buffer, 4);
        cmd.image_barrier(
            main.color(),
            main.color().all(),
            (vk::ImageLayout::GENERAL, S::COMPUTE_SHADER, A::SHADER_WRITE),
            (layout, stage, access),
        );
    }
}

/// Set 0's bindings of the ray list and the march list (with lookup
/// "hybrid" and a trace pass).
pub fn ray_list_bindings() -> [Binding; 2] {
    let stages = vk::ShaderStageFlags::FRAGMENT | vk::ShaderStageFlags::COMPUTE;
    [
        Binding::new(BINDING_RAYS, vk::DescriptorType::STORAGE_BUFFER, 1, stages),
        Binding::new(BINDING_MARCHES, vk::DescriptorType::STORAGE_BUFFER, 1, stages),
    ]
}
