//! What every probe image shares: one view per slot, and its first
//! contents (made once at creation, each waiting for the GPU).

use crate::error::Result;
use crate::render::frame::layout::ProbeLayout;
use crate::vk::image::{SHADER_READ, TRANSFER_DST, UNDEFINED};
use crate::vk::{Device, Image};
use ash::vk;

/// Clears every layer and level of `image` to transparent black and leaves it
/// ready for sampling (waits for the GPU: a creation step).
pub fn clear_for_sampling(device: &Device, image: &Image, label: &str) -> Result<()> {
    device.submit_and_wait(label, |cmd| {
        let all = image.all();
        cmd.image_barrier(image, all, UNDEFINED, TRANSFER_DST);
        cmd.clear_color_image(image, all, [0.0, 0.0, 0.0, 0.0]);
        cmd.image_barrier(image, all, TRANSFER_DST, SHADER_READ);
        Ok(())
    })
}

/// Clears every layer and level of `image` to `color` and leaves it in
/// GENERAL for good, for compute shaders to write and fragment and compute
/// shaders to read (waits for the GPU: a creation step).
pub fn clear_to_general(device: &Device, image: &Image, label: &str, color: [f32; 4]) -> Result<()> {
    device.submit_and_wait(label, |cmd| {
        let all = image.all();
        let general = (
            vk::ImageLayout::GENERAL,
            vk::PipelineStageFlags::TRANSFER,
            vk::AccessFlags::TRANSFER_WRITE,
        );
        cmd.image_barrier(image, all, UNDEFINED, general);
        cmd.clear_color_image_in(image, all, color, vk::ImageLayout::GENERAL);
        cmd.memory_barrier(
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE),
            (
                vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::FRAGMENT_SHADER,
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
            ),
        );
        Ok(())
    })
}

/// How a slot's images are viewed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlotView {
    /// Each image is a cube (six layers): the slot is one cube array.
    Cubes,
    /// Each image is a layer: the slot is one 2D array.
    Layers,
}

/// One view per slot of `image`, laid out by `layout` (every mip level),
/// named "`what` slot S".
pub fn slot_views(image: &mut Image, layout: ProbeLayout, kind: SlotView, what: &str) -> Result<Vec<vk::ImageView>> {
    let levels = 0..image.desc.mip_levels;
    (0..layout.slots)
        .map(|s| {
            let (view_type, layers) = match kind {
                SlotView::Cubes => (vk::ImageViewType::CUBE_ARRAY, layout.slot_cube_layers(s)),
                SlotView::Layers => {
                    let images = layout.slot_indices(s);
                    (vk::ImageViewType::TYPE_2D_ARRAY, images.start as u32..images.end as u32)
                }
            };
            image.view_levels(&format!("{what} slot {s}"), view_type, layers, levels.clone())
        })
        .collect()
}
