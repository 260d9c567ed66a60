//! The hardware path of the reference: the BVH's triangles (same order, same
//! camera-relative positions) in a bottom-level acceleration structure under a
//! one-instance top level, for `rayQueryEXT` in the reference's compute shader.

use super::bvh::Bvh;
use crate::error::{Error, Result};
use crate::vk::image::memory_barrier;
use crate::vk::{Buffer, Device};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub struct Accel {
    pub tlas: vk::AccelerationStructureKHR,
    blas: vk::AccelerationStructureKHR,
    _buffers: Vec<Buffer>,
    device: Arc<Device>,
}

fn address(device: &Device, b: &Buffer) -> vk::DeviceAddress {
    unsafe {
        device
            .raw
            .get_buffer_device_address(&vk::BufferDeviceAddressInfo::default().buffer(b.raw))
    }
}

impl Accel {
    pub fn build(device: &Arc<Device>, bvh: &Bvh) -> Result<Accel> {
        let Some(ext) = device.accel.as_ref() else {
            return Err(Error::BadInput("the device was not made for ray queries".into()));
        };
        let mut props = vk::PhysicalDeviceAccelerationStructurePropertiesKHR::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut props);
        unsafe {
            device
                .instance
                .get_physical_device_properties2(device.physical, &mut props2)
        };
        let scratch_align = props.min_acceleration_structure_scratch_offset_alignment.max(1) as u64;
        let input = vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR
            | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS;
        let storage =
            vk::BufferUsageFlags::ACCELERATION_STRUCTURE_STORAGE_KHR | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS;
        let scratch_usage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS;

        // Non-indexed triangles: vertex 3i + k is corner k of triangle i, so the
        // primitive index a ray query reports is the BVH's triangle index.
        let positions: Vec<[f32; 3]> = bvh
            .triangles
            .iter()
            .flat_map(|t| t.p.map(|p| p.truncate().to_array()))
            .collect();
        let count = bvh.triangles.len() as u32;
        let vertices = Buffer::with_data(device, "rt positions", bytemuck::cast_slice(&positions), input)?;
        let make = |ty: vk::AccelerationStructureTypeKHR,
                    geometry: vk::AccelerationStructureGeometryKHR<'_>,
                    primitives: u32,
                    name: &str|
         -> Result<(vk::AccelerationStructureKHR, Buffer, Buffer)> {
            let geometries = [geometry];
            let mut info = vk::AccelerationStructureBuildGeometryInfoKHR::default()
                .ty(ty)
                .flags(vk::BuildAccelerationStructureFlagsKHR::PREFER_FAST_TRACE)
                .mode(vk::BuildAccelerationStructureModeKHR::BUILD)
                .geometries(&geometries);
            let mut sizes = vk::AccelerationStructureBuildSizesInfoKHR::default();
            unsafe {
                ext.get_acceleration_structure_build_sizes(
                    vk::AccelerationStructureBuildTypeKHR::DEVICE,
                    &info,
                    &[primitives],
                    &mut sizes,
                )
            };
            let store = Buffer::new(
                device,
                name,
                sizes.acceleration_structure_size,
                storage,
                MemoryLocation::GpuOnly,
            )?;
            let create = vk::AccelerationStructureCreateInfoKHR::default()
                .buffer(store.raw)
                .size(sizes.acceleration_structure_size)
                .ty(ty);
            let accel = unsafe { ext.create_acceleration_structure(&create, None) }?;
            device.set_name(accel, name);
            let scratch = Buffer::new(
                device,
                &format!("{name} scratch"),
                sizes.build_scratch_size + scratch_align,
                scratch_usage,
                MemoryLocation::GpuOnly,
            )?;
            let scratch_address = address(device, &scratch).div_ceil(scratch_align) * scratch_align;
            info = info
                .dst_acceleration_structure(accel)
                .scratch_data(vk::DeviceOrHostAddressKHR {
                    device_address: scratch_address,
                });
            let range = [vk::AccelerationStructureBuildRangeInfoKHR::default().primitive_count(primitives)];
            device.submit_and_wait(name, |cmd| {
                // Earlier builds (the bottom level) are complete before this one reads them.
                memory_barrier(
                    device,
                    cmd,
                    (
                        vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR,
                        vk::AccessFlags::ACCELERATION_STRUCTURE_WRITE_KHR,
                    ),
                    (
                        vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR,
                        vk::AccessFlags::ACCELERATION_STRUCTURE_READ_KHR,
                    ),
                );
                unsafe { ext.cmd_build_acceleration_structures(cmd, &[info], &[&range]) };
                // The compute shader's ray queries read the result.
                memory_barrier(
                    device,
                    cmd,
                    (
                        vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR,
                        vk::AccessFlags::ACCELERATION_STRUCTURE_WRITE_KHR,
                    ),
                    (
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::AccessFlags::ACCELERATION_STRUCTURE_READ_KHR,
                    ),
                );
                Ok(())
            })?;
            Ok((accel, store, scratch))
        };

        let triangles = vk::AccelerationStructureGeometryTrianglesDataKHR::default()
            .vertex_format(vk::Format::R32G32B32_SFLOAT)
            .vertex_data(vk::DeviceOrHostAddressConstKHR {
                device_address: address(device, &vertices),
            })
            .vertex_stride(12)
            .max_vertex(count.saturating_mul(3).saturating_sub(1))
            .index_type(vk::IndexType::NONE_KHR);
        let geometry = vk::AccelerationStructureGeometryKHR::default()
            .geometry_type(vk::GeometryTypeKHR::TRIANGLES)
            .geometry(vk::AccelerationStructureGeometryDataKHR { triangles })
            .flags(vk::GeometryFlagsKHR::OPAQUE);
        let (blas, blas_store, blas_scratch) = make(
            vk::AccelerationStructureTypeKHR::BOTTOM_LEVEL,
            geometry,
            count,
            "rt bottom level",
        )?;

        let blas_address = unsafe {
            ext.get_acceleration_structure_device_address(
                &vk::AccelerationStructureDeviceAddressInfoKHR::default().acceleration_structure(blas),
            )
        };
        let instance = vk::AccelerationStructureInstanceKHR {
            transform: vk::TransformMatrixKHR {
                matrix: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            },
            instance_custom_index_and_mask: vk::Packed24_8::new(0, 0xff),
            instance_shader_binding_table_record_offset_and_flags: vk::Packed24_8::new(0, 0),
            acceleration_structure_reference: vk::AccelerationStructureReferenceKHR {
                device_handle: blas_address,
            },
        };
        // SAFETY: AccelerationStructureInstanceKHR is a plain repr(C) struct of
        // 64 bytes, as the API reads it.
        let instance_bytes = unsafe {
            std::slice::from_raw_parts(
                std::ptr::from_ref(&instance).cast::<u8>(),
                size_of::<vk::AccelerationStructureInstanceKHR>(),
            )
        };
        let instances = Buffer::with_data(device, "rt instance", instance_bytes, input)?;
        let geometry = vk::AccelerationStructureGeometryKHR::default()
            .geometry_type(vk::GeometryTypeKHR::INSTANCES)
            .geometry(vk::AccelerationStructureGeometryDataKHR {
                instances: vk::AccelerationStructureGeometryInstancesDataKHR::default().data(
                    vk::DeviceOrHostAddressConstKHR {
                        device_address: address(device, &instances),
                    },
                ),
            });
        let (tlas, tlas_store, tlas_scratch) =
            make(vk::AccelerationStructureTypeKHR::TOP_LEVEL, geometry, 1, "rt top level")?;
        Ok(Accel {
            tlas,
            blas,
            _buffers: vec![vertices, instances, blas_store, blas_scratch, tlas_store, tlas_scratch],
            device: device.clone(),
        })
    }
}

impl Drop for Accel {
    fn drop(&mut self) {
        if let Some(ext) = &self.device.accel {
            unsafe {
                ext.destroy_acceleration_structure(self.tlas, None);
                ext.destroy_acceleration_structure(self.blas, None);
            }
        }
    }
}
