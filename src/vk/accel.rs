//! Acceleration structures for hardware ray tracing: a bottom level over
//! non-indexed triangles (primitive i is corners 3i..3i+2, so the index a ray
//! reports is the caller's triangle index) under a one-instance top level.

use super::census::HandleKind;
use super::command::Cmd;
use super::deletion::Retired;
use super::{Buffer, Device};
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// One acceleration structure and the buffer that stores it.
pub struct AccelerationStructure {
    pub raw: vk::AccelerationStructureKHR,
    _store: Buffer,
    device: Arc<Device>,
}

impl Drop for AccelerationStructure {
    fn drop(&mut self) {
        self.device.retire(Retired::AccelerationStructure(self.raw));
    }
}

/// The top level over one bottom level of the caller's triangles.
pub struct Accel {
    pub tlas: AccelerationStructure,
    _blas: AccelerationStructure,
}

impl Accel {
    /// `triangles`: three corners each, in the order rays should report them.
    pub fn build(device: &Arc<Device>, triangles: &[[[f32; 3]; 3]]) -> Result<Accel> {
        let Some(ext) = device.accel.as_ref() else {
            return Err(Error::BadInput(
                "the device was not made for hardware ray tracing".into(),
            ));
        };
        let input = vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR
            | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS;
        let count = triangles.len() as u32;
        let vertices = Buffer::with_data(device, "rt positions", bytemuck::cast_slice(triangles), input)?;
        let geometry = vk::AccelerationStructureGeometryKHR::default()
            .geometry_type(vk::GeometryTypeKHR::TRIANGLES)
            .geometry(vk::AccelerationStructureGeometryDataKHR {
                triangles: vk::AccelerationStructureGeometryTrianglesDataKHR::default()
                    .vertex_format(vk::Format::R32G32B32_SFLOAT)
                    .vertex_data(vk::DeviceOrHostAddressConstKHR {
                        device_address: vertices.device_address(),
                    })
                    .vertex_stride(12)
                    .max_vertex(count.saturating_mul(3).saturating_sub(1))
                    .index_type(vk::IndexType::NONE_KHR),
            })
            .flags(vk::GeometryFlagsKHR::OPAQUE);
        let blas = build_one(
            device,
            ext,
            vk::AccelerationStructureTypeKHR::BOTTOM_LEVEL,
            geometry,
            count,
            "rt bottom level",
        )?;

        // SAFETY: the bottom level is alive.
        let blas_address = unsafe {
            ext.get_acceleration_structure_device_address(
                &vk::AccelerationStructureDeviceAddressInfoKHR::default().acceleration_structure(blas.raw),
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
                        device_address: instances.device_address(),
                    },
                ),
            });
        let tlas = build_one(
            device,
            ext,
            vk::AccelerationStructureTypeKHR::TOP_LEVEL,
            geometry,
            1,
            "rt top level",
        )?;
        // The inputs and scratch buffers are dropped here: the deletion queue
        // keeps them until the build submissions have completed.
        Ok(Accel { tlas, _blas: blas })
    }
}

/// Creates one acceleration structure of `geometry` and builds it on the GPU,
/// waiting for the build.
fn build_one(
    device: &Arc<Device>,
    ext: &ash::khr::acceleration_structure::Device,
    ty: vk::AccelerationStructureTypeKHR,
    geometry: vk::AccelerationStructureGeometryKHR<'_>,
    primitives: u32,
    name: &str,
) -> Result<AccelerationStructure> {
    let mut props = vk::PhysicalDeviceAccelerationStructurePropertiesKHR::default();
    device.query_properties(&mut props);
    let scratch_align = props.min_acceleration_structure_scratch_offset_alignment.max(1) as u64;
    let geometries = [geometry];
    let mut info = vk::AccelerationStructureBuildGeometryInfoKHR::default()
        .ty(ty)
        .flags(vk::BuildAccelerationStructureFlagsKHR::PREFER_FAST_TRACE)
        .mode(vk::BuildAccelerationStructureModeKHR::BUILD)
        .geometries(&geometries);
    let mut sizes = vk::AccelerationStructureBuildSizesInfoKHR::default();
    // SAFETY: the geometry info is complete for a size query.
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
        vk::BufferUsageFlags::ACCELERATION_STRUCTURE_STORAGE_KHR | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS,
        MemoryLocation::GpuOnly,
    )?;
    let create = vk::AccelerationStructureCreateInfoKHR::default()
        .buffer(store.raw)
        .size(sizes.acceleration_structure_size)
        .ty(ty);
    // SAFETY: the store buffer is alive and large enough.
    let raw = unsafe { ext.create_acceleration_structure(&create, None) }?;
    device.census.created(HandleKind::AccelerationStructure, 1);
    device.set_name(raw, name);
    // Owned at once: a failure below retires it.
    let accel = AccelerationStructure {
        raw,
        _store: store,
        device: device.clone(),
    };
    let scratch = Buffer::new(
        device,
        &format!("{name} scratch"),
        sizes.build_scratch_size + scratch_align,
        vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS,
        MemoryLocation::GpuOnly,
    )?;
    let scratch_address = scratch.device_address().div_ceil(scratch_align) * scratch_align;
    info = info
        .dst_acceleration_structure(raw)
        .scratch_data(vk::DeviceOrHostAddressKHR {
            device_address: scratch_address,
        });
    let range = [vk::AccelerationStructureBuildRangeInfoKHR::default().primitive_count(primitives)];
    device.submit_and_wait(name, |cmd: &Cmd<'_>| {
        let build = (
            vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR,
            vk::AccessFlags::ACCELERATION_STRUCTURE_WRITE_KHR,
        );
        // Earlier builds (the bottom level) are complete before this one reads them.
        cmd.memory_barrier(
            build,
            (
                vk::PipelineStageFlags::ACCELERATION_STRUCTURE_BUILD_KHR,
                vk::AccessFlags::ACCELERATION_STRUCTURE_READ_KHR,
            ),
        );
        // SAFETY: recording; the structure, inputs and scratch are alive until
        // the submission completes (the deletion queue holds dropped buffers).
        unsafe { ext.cmd_build_acceleration_structures(cmd.raw, &[info], &[&range]) };
        // Ray queries in compute shaders, or ray-tracing shaders, read the
        // result (the ray-tracing stage exists only where that pipeline is on).
        let readers = if device.rt.is_some() {
            vk::PipelineStageFlags::RAY_TRACING_SHADER_KHR
        } else {
            vk::PipelineStageFlags::COMPUTE_SHADER
        };
        cmd.memory_barrier(build, (readers, vk::AccessFlags::ACCELERATION_STRUCTURE_READ_KHR));
        Ok(())
    })?;
    Ok(accel)
}
