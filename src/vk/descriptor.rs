//! Descriptor set layouts, pools sized from the layouts they serve, and a small
//! writer for sets. Binding numbers and shapes are the callers'; this module
//! only turns them into Vulkan objects.

use super::census::HandleKind;
use super::deletion::Retired;
use super::image::Sampler;
use super::{Buffer, Device};
use crate::error::Result;
use ash::vk;
use std::collections::BTreeMap;
use std::sync::Arc;

/// One binding of a set: its number, type, array size and the stages that see it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Binding {
    pub binding: u32,
    pub ty: vk::DescriptorType,
    pub count: u32,
    pub stages: vk::ShaderStageFlags,
}

impl Binding {
    pub fn new(binding: u32, ty: vk::DescriptorType, count: u32, stages: vk::ShaderStageFlags) -> Binding {
        Binding {
            binding,
            ty,
            count,
            stages,
        }
    }
}

pub struct DescriptorSetLayout {
    pub raw: vk::DescriptorSetLayout,
    pub bindings: Vec<Binding>,
    device: Arc<Device>,
}

impl DescriptorSetLayout {
    pub fn new(device: &Arc<Device>, name: &str, bindings: &[Binding]) -> Result<DescriptorSetLayout> {
        let raw_bindings: Vec<_> = bindings
            .iter()
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b.binding)
                    .descriptor_type(b.ty)
                    .descriptor_count(b.count)
                    .stage_flags(b.stages)
            })
            .collect();
        // SAFETY: the bindings outlive the call.
        let raw = unsafe {
            device.raw.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&raw_bindings),
                None,
            )
        }?;
        device.census.created(HandleKind::DescriptorSetLayout, 1);
        device.set_name(raw, name);
        Ok(DescriptorSetLayout {
            raw,
            bindings: bindings.to_vec(),
            device: device.clone(),
        })
    }
}

impl Drop for DescriptorSetLayout {
    fn drop(&mut self) {
        self.device.retire(Retired::DescriptorSetLayout(self.raw));
    }
}

/// Pool sizes for `sets` sets of each layout: every binding's descriptors times
/// the number of sets, summed by type.
pub fn pool_sizes(layouts: &[(&DescriptorSetLayout, u32)]) -> Vec<vk::DescriptorPoolSize> {
    let of: Vec<(&[Binding], u32)> = layouts.iter().map(|(l, n)| (&l.bindings[..], *n)).collect();
    pool_sizes_of(&of)
}

fn pool_sizes_of(layouts: &[(&[Binding], u32)]) -> Vec<vk::DescriptorPoolSize> {
    let mut by_type: BTreeMap<i32, u32> = BTreeMap::new();
    for (bindings, sets) in layouts {
        for b in bindings.iter() {
            *by_type.entry(b.ty.as_raw()).or_default() += b.count * sets;
        }
    }
    by_type
        .into_iter()
        .map(|(ty, count)| vk::DescriptorPoolSize {
            ty: vk::DescriptorType::from_raw(ty),
            descriptor_count: count,
        })
        .collect()
}

/// A pool holding exactly the sets it was made for; destroying it frees them.
pub struct DescriptorPool {
    pub raw: vk::DescriptorPool,
    device: Arc<Device>,
}

impl DescriptorPool {
    /// A pool for `sets` sets of each of `layouts`, allocated at once: the sets
    /// come back per layout, in the order given.
    pub fn with_sets(
        device: &Arc<Device>,
        name: &str,
        layouts: &[(&DescriptorSetLayout, u32)],
    ) -> Result<(DescriptorPool, Vec<Vec<vk::DescriptorSet>>)> {
        let sizes = pool_sizes(layouts);
        let max_sets: u32 = layouts.iter().map(|(_, n)| n).sum();
        // SAFETY: the sizes outlive the call.
        let raw = unsafe {
            device.raw.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(max_sets.max(1))
                    .pool_sizes(&sizes),
                None,
            )
        }?;
        device.census.created(HandleKind::DescriptorPool, 1);
        device.set_name(raw, name);
        // Owned at once: a failed allocation below retires the pool.
        let pool = DescriptorPool {
            raw,
            device: device.clone(),
        };
        let mut sets = Vec::with_capacity(layouts.len());
        for (layout, n) in layouts {
            if *n == 0 {
                sets.push(Vec::new());
                continue;
            }
            let raw_layouts = vec![layout.raw; *n as usize];
            // SAFETY: the pool was sized for these sets.
            let allocated = unsafe {
                device.raw.allocate_descriptor_sets(
                    &vk::DescriptorSetAllocateInfo::default()
                        .descriptor_pool(raw)
                        .set_layouts(&raw_layouts),
                )
            }?;
            sets.push(allocated);
        }
        Ok((pool, sets))
    }
}

impl Drop for DescriptorPool {
    fn drop(&mut self) {
        self.device.retire(Retired::DescriptorPool(self.raw));
    }
}

enum Info {
    Buffers(Vec<vk::DescriptorBufferInfo>),
    Images(Vec<vk::DescriptorImageInfo>),
    Accel(Vec<vk::AccelerationStructureKHR>),
}

/// Collects the writes of one set, then applies them in one call.
pub struct SetWriter {
    set: vk::DescriptorSet,
    writes: Vec<(u32, vk::DescriptorType, Info)>,
}

impl SetWriter {
    pub fn new(set: vk::DescriptorSet) -> SetWriter {
        SetWriter {
            set,
            writes: Vec::new(),
        }
    }

    /// The whole of `buffer` at `binding`.
    pub fn buffer(self, binding: u32, ty: vk::DescriptorType, buffer: &Buffer) -> SetWriter {
        self.buffer_range(binding, ty, buffer, vk::WHOLE_SIZE)
    }

    /// The first `range` bytes of `buffer` (dynamic uniform buffers add an offset).
    pub fn buffer_range(mut self, binding: u32, ty: vk::DescriptorType, buffer: &Buffer, range: u64) -> SetWriter {
        let info = vk::DescriptorBufferInfo {
            buffer: buffer.raw,
            offset: 0,
            range,
        };
        self.writes.push((binding, ty, Info::Buffers(vec![info])));
        self
    }

    /// Combined image samplers at `binding`, one per array element, each view in
    /// SHADER_READ_ONLY_OPTIMAL.
    pub fn images(mut self, binding: u32, views: &[(vk::ImageView, &Sampler)]) -> SetWriter {
        let infos = views
            .iter()
            .map(|(view, sampler)| vk::DescriptorImageInfo {
                sampler: sampler.raw,
                image_view: *view,
                image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            })
            .collect();
        self.writes
            .push((binding, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, Info::Images(infos)));
        self
    }

    /// One combined image sampler at `binding`, its view in `layout`.
    pub fn image_in(
        mut self,
        binding: u32,
        view: vk::ImageView,
        sampler: &Sampler,
        layout: vk::ImageLayout,
    ) -> SetWriter {
        let info = vk::DescriptorImageInfo {
            sampler: sampler.raw,
            image_view: view,
            image_layout: layout,
        };
        self.writes.push((
            binding,
            vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            Info::Images(vec![info]),
        ));
        self
    }

    /// One storage image at `binding`, in GENERAL (the only layout storage allows).
    pub fn storage_image(mut self, binding: u32, view: vk::ImageView) -> SetWriter {
        let info = vk::DescriptorImageInfo {
            sampler: vk::Sampler::null(),
            image_view: view,
            image_layout: vk::ImageLayout::GENERAL,
        };
        self.writes
            .push((binding, vk::DescriptorType::STORAGE_IMAGE, Info::Images(vec![info])));
        self
    }

    pub fn acceleration_structure(mut self, binding: u32, tlas: vk::AccelerationStructureKHR) -> SetWriter {
        self.writes.push((
            binding,
            vk::DescriptorType::ACCELERATION_STRUCTURE_KHR,
            Info::Accel(vec![tlas]),
        ));
        self
    }

    /// Applies every write. The handles written must be alive (they come from
    /// wrappers the caller holds).
    pub fn write(self, device: &Device) {
        let mut accel_infos: Vec<vk::WriteDescriptorSetAccelerationStructureKHR<'_>> = self
            .writes
            .iter()
            .filter_map(|(_, _, info)| match info {
                Info::Accel(a) => {
                    Some(vk::WriteDescriptorSetAccelerationStructureKHR::default().acceleration_structures(a))
                }
                _ => None,
            })
            .collect();
        let mut accel_iter = accel_infos.iter_mut();
        let writes: Vec<vk::WriteDescriptorSet<'_>> = self
            .writes
            .iter()
            .map(|(binding, ty, info)| {
                let w = vk::WriteDescriptorSet::default()
                    .dst_set(self.set)
                    .dst_binding(*binding)
                    .descriptor_type(*ty);
                match info {
                    Info::Buffers(b) => w.buffer_info(b),
                    Info::Images(i) => w.image_info(i),
                    Info::Accel(a) => {
                        let mut w = w.push_next(accel_iter.next().expect("one info per acceleration write"));
                        w.descriptor_count = a.len() as u32;
                        w
                    }
                }
            })
            .collect();
        // SAFETY: the set and every handle written are alive; the infos outlive the call.
        unsafe { device.raw.update_descriptor_sets(&writes, &[]) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pool_sizes_count_every_binding_of_every_set() {
        // No device needed: build the layout's record by hand.
        let stages = vk::ShaderStageFlags::FRAGMENT;
        let bindings = [
            Binding::new(0, vk::DescriptorType::UNIFORM_BUFFER, 1, stages),
            Binding::new(1, vk::DescriptorType::STORAGE_BUFFER, 1, stages),
            Binding::new(2, vk::DescriptorType::COMBINED_IMAGE_SAMPLER, 16, stages),
            Binding::new(3, vk::DescriptorType::STORAGE_BUFFER, 1, stages),
        ];
        let count =
            |sizes: &[vk::DescriptorPoolSize], ty| sizes.iter().find(|s| s.ty == ty).map_or(0, |s| s.descriptor_count);
        let sizes = pool_sizes_of(&[(&bindings[..], 3), (&bindings[1..2], 2)]);
        assert_eq!(count(&sizes, vk::DescriptorType::UNIFORM_BUFFER), 3);
        assert_eq!(count(&sizes, vk::DescriptorType::STORAGE_BUFFER), 2 * 3 + 2);
        assert_eq!(count(&sizes, vk::DescriptorType::COMBINED_IMAGE_SAMPLER), 48);
        assert_eq!(sizes.len(), 3, "one entry per type");
    }
}
