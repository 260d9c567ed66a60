//! Buffers with their memory; freed on drop (see `Device::submit_and_wait` for
//! why dropping is safe once a frame has returned).

use super::Device;
use crate::error::Result;
use ash::vk;
use gpu_allocator::vulkan::Allocation;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub struct Buffer {
    pub raw: vk::Buffer,
    pub size: u64,
    allocation: Option<Allocation>,
    device: Arc<Device>,
}

impl Buffer {
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer> {
        let size = size.max(16);
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        let raw = unsafe { device.raw.create_buffer(&info, None) }?;
        let requirements = unsafe { device.raw.get_buffer_memory_requirements(raw) };
        let allocation = match device.allocate(name, requirements, location, true) {
            Ok(a) => a,
            Err(e) => {
                unsafe { device.raw.destroy_buffer(raw, None) };
                return Err(e);
            }
        };
        unsafe {
            device
                .raw
                .bind_buffer_memory(raw, allocation.memory(), allocation.offset())
        }?;
        device.set_name(raw, name);
        Ok(Buffer {
            raw,
            size,
            allocation: Some(allocation),
            device: device.clone(),
        })
    }

    /// A host-visible buffer filled with `data`.
    pub fn with_data(device: &Arc<Device>, name: &str, data: &[u8], usage: vk::BufferUsageFlags) -> Result<Buffer> {
        let mut b = Buffer::new(device, name, data.len() as u64, usage, MemoryLocation::CpuToGpu)?;
        b.write(0, data);
        Ok(b)
    }

    /// Copies `data` into a host-visible buffer at `offset`.
    pub fn write(&mut self, offset: usize, data: &[u8]) {
        let slice = self.mapped_mut();
        slice[offset..offset + data.len()].copy_from_slice(data);
    }

    /// The mapped memory. Invariant: only host-visible buffers are mapped, and
    /// gpu-allocator maps every host-visible allocation persistently.
    pub fn mapped(&self) -> &[u8] {
        let a = self.allocation.as_ref().expect("allocation lives until drop");
        &a.mapped_slice().expect("buffer is host visible")[..self.size as usize]
    }

    pub fn mapped_mut(&mut self) -> &mut [u8] {
        let size = self.size as usize;
        let a = self.allocation.as_mut().expect("allocation lives until drop");
        &mut a.mapped_slice_mut().expect("buffer is host visible")[..size]
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        unsafe { self.device.raw.destroy_buffer(self.raw, None) };
        if let Some(a) = self.allocation.take() {
            self.device.free(a);
        }
    }
}
