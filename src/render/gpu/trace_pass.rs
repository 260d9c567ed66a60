//! Lookup "hybrid"'s trace pass. The main pass appends each ray its probe
//! cannot answer to the frame's ray list (`RayList`: its origin, direction,
//! reflections left, weight and pixel; `glsl/include/rays.glsl`); this pass
//! then traces the list in a compute shader (`glsl/trace_rays.comp`),
//! dispatched indirectly by the list's own group count, and writes each
//! ray's weighted radiance into its pixel of the main colour. A pixel appends
//! at most one ray, so the trace is also the resolve: no two rays write one
//! pixel. The cost follows the rays traced, not the fragments near one.

use super::main_pass::MainTarget;
use crate::error::Result;
use crate::gpu_scene::bindings::{BINDING_RAYS, BINDING_TRACE_TARGET};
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
/// Most rays a list holds. A fragment that appends one adds 8 (index + 1)
/// to its alpha flag, which a float keeps exactly up to 2^24; past the list's
/// end a fragment traces its ray itself.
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

/// A frame's ray list: host-visible, so the frame's report reads its count
/// (and tests its rays) once the frame is done.
pub struct RayList {
    pub buffer: Buffer,
    pub capacity: u32,
}

impl RayList {
    /// A list for a main pass of `pixels` pixels (one ray each; overdraw may
    /// list more, and a fragment past the end traces its ray in place).
    pub fn new(device: &Arc<Device>, name: &str, pixels: u64) -> Result<RayList> {
        let capacity = pixels.min(MAX_RAYS as u64) as u32;
        let buffer = Buffer::new(
            device,
            name,
            HEADER_BYTES + capacity as u64 * RAY_BYTES,
            vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::INDIRECT_BUFFER
                | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        Ok(RayList { buffer, capacity })
    }

    /// Empties the list before the main pass appends to it: no rays, no
    /// groups (one row and layer of them).
    pub fn record_clear(&self, cmd: &Cmd<'_>) {
        cmd.update_buffer(&self.buffer, 0, bytemuck::cast_slice(&[0u32, 0, 1, 1]));
        cmd.memory_barrier(
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE),
            (
                vk::PipelineStageFlags::FRAGMENT_SHADER,
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
            ),
        );
    }

    /// How many rays the last finished frame appended (some may have been
    /// covered by a nearer fragment after, and not traced), and how many of
    /// them the list held.
    pub fn count(&self) -> (u32, u32) {
        let header: &[u32] = bytemuck::cast_slice(&self.buffer.mapped()[..HEADER_BYTES as usize]);
        (header[0], header[0].min(self.capacity))
    }

    /// The rays the list holds, in the order they were appended.
    pub fn rays(&self) -> Vec<ListedRay> {
        let (_, held) = self.count();
        let bytes = &self.buffer.mapped()[HEADER_BYTES as usize..];
        let words: &[u32] = bytemuck::cast_slice(&bytes[..held as usize * RAY_BYTES as usize]);
        words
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

/// The trace pass's pipeline and its set (the main colour as a storage image).
pub struct TracePass {
    layout: PipelineLayout,
    pipeline: Pipeline,
    set: vk::DescriptorSet,
    _pool: DescriptorPool,
    _set_layout: DescriptorSetLayout,
}

impl TracePass {
    /// Traces with `scene_layout` (set 0, which binds the ray list) into
    /// `main`'s colour.
    pub fn new(device: &Arc<Device>, scene_layout: &DescriptorSetLayout, main: &MainTarget) -> Result<TracePass> {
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
        let layout =
            PipelineLayout::with_push_stages(device, "trace pass layout", &[scene_layout, &set_layout], 0, compute)?;
        let shader = if device.info.dynamic_indexing {
            "trace_rays.comp"
        } else {
            "trace_rays_static.comp"
        };
        let pipeline = Pipeline::compute(device, "trace pass", &ShaderModule::new(device, shader)?, &layout)?;
        let (pool, mut sets) = DescriptorPool::with_sets(device, "trace pass sets", &[(&set_layout, 1)])?;
        let set = sets.remove(0)[0];
        SetWriter::new(set)
            .storage_image(BINDING_TRACE_TARGET, main.color_view)
            .write(device);
        Ok(TracePass {
            layout,
            pipeline,
            set,
            _pool: pool,
            _set_layout: set_layout,
        })
    }

    /// Records the trace of `rays` into `main`'s colour (`Op::Trace`), then
    /// what the main pass leaves for the frame's end: the colour back in the
    /// layout its reader expects, and the read-back copy.
    pub fn record(&self, cmd: &Cmd<'_>, scene_set: vk::DescriptorSet, rays: &RayList, main: &MainTarget) {
        type S = vk::PipelineStageFlags;
        type A = vk::AccessFlags;
        let compute = (S::COMPUTE_SHADER, A::SHADER_READ | A::SHADER_WRITE);
        let (layout, stage, access) = main.final_state();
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
        cmd.bind_pipeline(bind, &self.pipeline);
        cmd.bind_sets(bind, &self.layout, 0, &[scene_set, self.set], &[]);
        cmd.dispatch_indirect(&rays.buffer, 4);
        cmd.image_barrier(
            main.color(),
            main.color().all(),
            (vk::ImageLayout::GENERAL, S::COMPUTE_SHADER, A::SHADER_WRITE),
            (layout, stage, access),
        );
    }
}

/// Set 0's binding of the ray list (with lookup "hybrid" and a trace pass).
pub fn ray_list_binding() -> Binding {
    Binding::new(
        BINDING_RAYS,
        vk::DescriptorType::STORAGE_BUFFER,
        1,
        vk::ShaderStageFlags::FRAGMENT | vk::ShaderStageFlags::COMPUTE,
    )
}
