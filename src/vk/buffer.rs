//! Buffers with their memory. Dropping one retires it to the deletion queue,
//! so it may be dropped while a submission that reads it still runs.

use super::census::HandleKind;
use super::deletion::Retired;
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
        // SAFETY: a valid create info on a live device.
        let raw = unsafe { device.raw.create_buffer(&info, None) }?;
        device.census.created(HandleKind::Buffer, 1);
        // Owned at once: an error below retires the handle through Drop.
        let mut buffer = Buffer {
            raw,
            size,
            allocation: None,
            device: device.clone(),
        };
        // SAFETY: the buffer was just created on this device.
        let requirements = unsafe { device.raw.get_buffer_memory_requirements(raw) };
        let allocation = buffer
            .allocation
            .insert(device.allocate(name, requirements, location, true)?);
        // SAFETY: fresh memory of the required size and alignment, bound once.
        unsafe {
            device
                .raw
                .bind_buffer_memory(raw, allocation.memory(), allocation.offset())
        }?;
        device.set_name(raw, name);
        Ok(buffer)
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

    /// The buffer's GPU address (devices made for ray tracing).
    pub fn device_address(&self) -> vk::DeviceAddress {
        // SAFETY: the buffer is alive; callers create it with SHADER_DEVICE_ADDRESS.
        unsafe {
            self.device
                .raw
                .get_buffer_device_address(&vk::BufferDeviceAddressInfo::default().buffer(self.raw))
        }
    }

    /// The whole buffer, for a descriptor.
    pub fn whole(&self) -> vk::DescriptorBufferInfo {
        vk::DescriptorBufferInfo {
            buffer: self.raw,
            offset: 0,
            range: vk::WHOLE_SIZE,
        }
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        self.device.retire(Retired::Buffer(self.raw, self.allocation.take()));
    }
}
