//! The rasterizer's descriptor set 1: the frame's draws and the probes of the
//! slot a pass samples, as one cube-map array and one 2D array of the planar ones.

use super::planar::PlanarTargets;
use super::prefilter::Prefilter;
use super::probe::ProbeTargets;
use crate::gpu_scene::bindings::{
    BINDING_DFG, BINDING_DISTANCES, BINDING_DRAWS, BINDING_FILTERED, BINDING_PLANAR, BINDING_PROBES,
    BINDING_SELF_NODES, BINDING_SELF_TRIANGLES,
};
use crate::gpu_scene::bvh::BvhBuffers;
use crate::vk::{Binding, Buffer, Device, SetWriter};
use ash::vk;

/// Set 1's bindings. The march pass (lookup "hybrid") reads the draws, the
/// probes and their distances in compute. `self_trace`: the self BVH's two
/// buffers, which mirror fragments and the march pass read.
pub fn raster_set_bindings(self_trace: bool) -> Vec<Binding> {
    type S = vk::ShaderStageFlags;
    let marched = S::FRAGMENT | S::COMPUTE;
    let storage = vk::DescriptorType::STORAGE_BUFFER;
    let mut bindings = vec![
        Binding::new(
            BINDING_DRAWS,
            vk::DescriptorType::STORAGE_BUFFER,
            1,
            S::VERTEX | marched,
        ),
        Binding::new(BINDING_PROBES, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, 1, marched),
        Binding::new(
            BINDING_DISTANCES,
            vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            1,
            marched,
        ),
        Binding::new(
            BINDING_PLANAR,
            vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            1,
            vk::ShaderStageFlags::FRAGMENT,
        ),
        Binding::new(
            BINDING_FILTERED,
            vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            1,
            vk::ShaderStageFlags::FRAGMENT,
        ),
        // The trace pass shades a rough mirror a ray meets (trace.glsl).
        Binding::new(BINDING_DFG, storage, 1, marched),
    ];
    if self_trace {
        bindings.push(Binding::new(BINDING_SELF_NODES, storage, 1, marched));
        bindings.push(Binding::new(BINDING_SELF_TRIANGLES, storage, 1, marched));
    }
    bindings
}

/// Writes set 1: `draws` and the self BVH (where the layout has it), and
/// every probe's cube and planar image in `slot` (None: the placeholders).
pub fn write_raster_set(
    device: &Device,
    set: vk::DescriptorSet,
    (draws, self_bvh): (&Buffer, Option<&BvhBuffers>),
    (probes, planar): (&ProbeTargets, &PlanarTargets),
    (prefilter, dfg): (Option<&Prefilter>, &Buffer),
    slot: Option<usize>,
) {
    let (distances, layout) = probes.distance_view();
    let mut writer = SetWriter::new(set)
        .buffer(BINDING_DRAWS, vk::DescriptorType::STORAGE_BUFFER, draws)
        .images(BINDING_PROBES, &[(probes.slot_view(slot), &probes.sampler)])
        .image_in(BINDING_DISTANCES, distances, &probes.nearest, layout)
        .images(BINDING_PLANAR, &[(planar.slot_view(slot), &planar.sampler)])
        .buffer(BINDING_DFG, vk::DescriptorType::STORAGE_BUFFER, dfg);
    if let Some(bvh) = self_bvh {
        writer = writer
            .buffer(BINDING_SELF_NODES, vk::DescriptorType::STORAGE_BUFFER, &bvh.nodes)
            .buffer(
                BINDING_SELF_TRIANGLES,
                vk::DescriptorType::STORAGE_BUFFER,
                &bvh.triangles,
            );
    }
    // Rough mirrors sample the slot's prefiltered cubes (in GENERAL); the
    // other sets, which no rough mirror reads, the placeholder.
    match (prefilter, slot) {
        (Some(p), Some(s)) => writer.image_in(
            BINDING_FILTERED,
            p.slot_view(s),
            &probes.sampler,
            vk::ImageLayout::GENERAL,
        ),
        _ => writer.images(BINDING_FILTERED, &[(probes.slot_view(None), &probes.sampler)]),
    }
    .write(device);
}
