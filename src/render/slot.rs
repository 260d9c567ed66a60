//! What one frame in flight owns: its uniforms, views, draws, BVH, sets,
//! read-back buffer and timestamps, made once and rewritten each frame.

use super::frame::data::{FrameData, GpuDraw};
use super::gpu::main_pass::MainTarget;
use super::gpu::planar::PlanarTargets;
use super::gpu::prefilter::Prefilter;
use super::gpu::probe::ProbeTargets;
use super::gpu::sets;
use super::gpu::timing::PassStamps;
use super::gpu::trace_pass::FrameRays;
use super::plan::FramePlan;
use super::plan::Work;
use super::report::{RoundProbe, RoundsReport};
use super::self_bvh::SelfBvh;
use crate::error::{Error, Result};
use crate::gpu_scene::bindings::{BINDING_MARCHES, BINDING_RAYS};
use crate::gpu_scene::bvh::{Bvh, BvhBuffers};
use crate::gpu_scene::view::GpuView;
use crate::gpu_scene::{write_scene_set, GpuScene, SceneSetInputs};
use crate::scene::Scene;
use crate::vk::timing::Timestamps;
use crate::vk::Serial;
use crate::vk::{Buffer, DescriptorPool, DescriptorSetLayout, Device, SetWriter};
use ash::vk;
use std::sync::Arc;

/// A frame submitted and not yet finished.
pub struct Pending {
    pub serial: Serial,
    pub ssaa: u32,
    pub work: Work,
    pub rounds: RoundsReport,
    pub cpu_ms: f64,
    pub plan_ms: f64,
    /// The timed passes and how many stamps were written (0: not timed).
    pub passes: Vec<PassStamps>,
    pub stamps: u32,
    /// The frame was several submissions (`converge`): its GPU time is the
    /// sum of its rounds and main pass, not the span from first to last stamp.
    pub gpu_sums_passes: bool,
    /// `Renderer::capture_rounds`: each round's cube probes as it left them.
    pub round_probes: Vec<RoundProbe>,
}

/// What one frame in flight owns.
pub struct FrameSlot {
    pub frame_uniforms: Buffer,
    pub views: Buffer,
    pub draws: Buffer,
    /// Lookup "trace": the BVH's nodes and triangles.
    pub bvh: Option<BvhBuffers>,
    /// The scene time the BVH was built for (None: a still scene, built once).
    pub bvh_time: Option<f64>,
    pub scene_set: vk::DescriptorSet,
    /// `probe_sets[s]` binds the draws and every probe's cube in slot s; the
    /// last binds the placeholder (passes that sample no probe). A round binds
    /// the slot it reads, never the one it writes.
    pub probe_sets: Vec<vk::DescriptorSet>,
    pub readback: Buffer,
    /// Lookup "hybrid" with a trace pass: the march and ray lists.
    pub lists: Option<FrameRays>,
    /// As many as the frame's pass list writes (`PassList::stamp_count`),
    /// made again larger when a frame needs more.
    pub timestamps: Option<Timestamps>,
    pub pending: Option<Pending>,
}

impl FrameSlot {
    /// Frame slot `i`'s buffers, made for `data`'s sizes, with its sets.
    pub fn new(
        device: &Arc<Device>,
        i: usize,
        scene: &Scene,
        data: &FrameData,
        (scene_set, probe_sets): (vk::DescriptorSet, Vec<vk::DescriptorSet>),
        main: &MainTarget,
        (stamps, trace_pass): (u32, bool),
    ) -> Result<FrameSlot> {
        let name = |what: &str| format!("frame {i} {what}");
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let bvh = if scene.render.lookup.traces() {
            Some(BvhBuffers::new(
                device,
                &name("bvh"),
                &Bvh::build(scene, scene.camera.eye),
            )?)
        } else {
            None
        };
        device.set_name(scene_set, &name("scene set"));
        for (s, set) in probe_sets.iter().enumerate() {
            device.set_name(*set, &name(&format!("draws, probes of slot {s}")));
        }
        if let Some(last) = probe_sets.last() {
            device.set_name(*last, &name("draws, no probes"));
        }
        Ok(FrameSlot {
            frame_uniforms: buffer_for(
                device,
                &name("uniforms"),
                &[data.frame],
                vk::BufferUsageFlags::UNIFORM_BUFFER,
            )?,
            views: buffer_for::<GpuView>(device, &name("views"), &data.views, storage)?,
            draws: buffer_for::<GpuDraw>(device, &name("draws"), &data.draws, storage)?,
            bvh,
            bvh_time: Some(scene.time).filter(|_| scene.is_animated()),
            scene_set,
            timestamps: Timestamps::new(device, &name("timestamps"), stamps)?,
            probe_sets,
            readback: main.readback(device, &name("read-back"))?,
            lists: if trace_pass {
                Some(FrameRays::new(
                    device,
                    [&name("march list"), &name("ray list")],
                    main.width as u64 * main.height as u64,
                )?)
            } else {
                None
            },
            pending: None,
        })
    }

    /// `count` frame slots, with the descriptor pool of their sets: per slot
    /// set 0 and a set 1 per probe slot plus one binding no probe.
    pub fn all(
        device: &Arc<Device>,
        (scene, plan, gpu, self_bvh): (&Scene, &FramePlan, &GpuScene, Option<&SelfBvh>),
        set_layouts: &[DescriptorSetLayout; 2],
        (probes, planar, main): (&ProbeTargets, &PlanarTargets, &MainTarget),
        rough: (Option<&Prefilter>, &Buffer),
        stamps: (u32, bool),
        count: usize,
    ) -> Result<(DescriptorPool, Vec<FrameSlot>)> {
        let probe_slots = if plan.probes.is_empty() {
            0
        } else {
            plan.slot_count() as u32
        } + 1;
        let n = count as u32;
        let (pool, mut allocated) = DescriptorPool::with_sets(
            device,
            "renderer sets",
            &[(&set_layouts[0], n), (&set_layouts[1], n * probe_slots)],
        )?;
        let (scene_sets, mut probe_sets) = (allocated.remove(0), allocated.remove(0));
        let roots = self_bvh.map_or(&[][..], |b| &b.roots);
        let data = FrameData::build(scene, plan, roots);
        let mut slots = Vec::with_capacity(count);
        for (i, scene_set) in scene_sets.into_iter().enumerate() {
            let sets = (scene_set, probe_sets.drain(..probe_slots as usize).collect());
            let slot = FrameSlot::new(device, i, scene, &data, sets, main, stamps)?;
            slot.write_sets(device, gpu, (probes, planar), rough, self_bvh.map(|b| &b.buffers));
            slots.push(slot);
        }
        Ok((pool, slots))
    }

    /// Points set 0 at this slot's buffers and each set 1 at its draws and at
    /// the probes of its slot.
    pub fn write_sets(
        &self,
        device: &Device,
        gpu: &GpuScene,
        targets: (&ProbeTargets, &PlanarTargets),
        rough: (Option<&Prefilter>, &Buffer),
        self_bvh: Option<&BvhBuffers>,
    ) {
        let inputs = SceneSetInputs {
            frame_uniforms: &self.frame_uniforms,
            views: &self.views,
            bvh: self.bvh.as_ref(),
        };
        write_scene_set(device, self.scene_set, gpu, &inputs);
        if let Some(lists) = &self.lists {
            SetWriter::new(self.scene_set)
                .buffer(BINDING_RAYS, vk::DescriptorType::STORAGE_BUFFER, &lists.rays.buffer)
                .buffer(
                    BINDING_MARCHES,
                    vk::DescriptorType::STORAGE_BUFFER,
                    &lists.marches.buffer,
                )
                .write(device);
        }
        let last = self.probe_sets.len() - 1;
        for (slot, set) in self.probe_sets.iter().enumerate() {
            let read = (slot < last).then_some(slot);
            sets::write_raster_set(device, *set, (&self.draws, self_bvh), targets, rough, read);
        }
    }
}

pub fn buffer_for<T: bytemuck::Pod>(
    device: &Arc<Device>,
    name: &str,
    items: &[T],
    usage: vk::BufferUsageFlags,
) -> Result<Buffer> {
    Buffer::with_data(device, name, bytemuck::cast_slice(items), usage)
}

/// Writes `items` into a buffer made for this plan's shape.
pub fn rewrite<T: bytemuck::Pod>(buffer: &mut Buffer, items: &[T]) -> Result<()> {
    let bytes: &[u8] = bytemuck::cast_slice(items);
    if bytes.len() as u64 > buffer.size {
        return Err(Error::BadInput(
            "the frame needs more views or draws than the renderer was made for".into(),
        ));
    }
    buffer.write(0, bytes);
    Ok(())
}
