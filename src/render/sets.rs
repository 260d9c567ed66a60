//! The rasterizer's descriptor set 1: the frame's draws and the probe cubes as
//! one bounce-round state leaves them (placeholders where a probe has none).

use super::probe::ProbeTargets;
use crate::gpu_scene::bindings::{BINDING_DRAWS, BINDING_PROBES, MAX_PROBES};
use crate::gpu_scene::GpuScene;
use crate::vk::{Binding, Buffer, Device, SetWriter};
use ash::vk;

pub fn raster_set_bindings() -> Vec<Binding> {
    let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
    vec![
        Binding::new(BINDING_DRAWS, vk::DescriptorType::STORAGE_BUFFER, 1, stages),
        Binding::new(
            BINDING_PROBES,
            vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            MAX_PROBES,
            vk::ShaderStageFlags::FRAGMENT,
        ),
    ]
}

/// Writes set 1: `draws`, and per probe p the cube of slot `slots[p]`.
pub fn write_raster_set(
    device: &Device,
    set: vk::DescriptorSet,
    draws: &Buffer,
    probes: &ProbeTargets,
    gpu: &GpuScene,
    slots: &[Option<usize>],
) {
    let cubes: Vec<_> = (0..MAX_PROBES as usize)
        .map(|p| match (probes.cubes.get(p), slots.get(p).copied().flatten()) {
            (Some(cube), Some(slot)) => (cube.slots[slot].cube_view, &gpu.clamp_sampler),
            _ => (probes.placeholder.view, &gpu.clamp_sampler),
        })
        .collect();
    SetWriter::new(set)
        .buffer(BINDING_DRAWS, vk::DescriptorType::STORAGE_BUFFER, draws)
        .images(BINDING_PROBES, &cubes)
        .write(device);
}
