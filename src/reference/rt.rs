//! The reference's third path: a ray-tracing pipeline (VK_KHR_ray_tracing_pipeline)
//! whose ray-generation shader is the reference's per-pixel loop, with a
//! closest-hit and a miss shader that report what `traceRayEXT` found, and its
//! shader binding table.

use crate::error::{Error, Result};
use crate::vk::pipeline::{PipelineLayout, ShaderModule};
use crate::vk::{Buffer, Device};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::ffi::CStr;
use std::sync::Arc;

const ENTRY: &CStr = c"main";

pub struct RtPipeline {
    pub raw: vk::Pipeline,
    pub raygen: vk::StridedDeviceAddressRegionKHR,
    pub miss: vk::StridedDeviceAddressRegionKHR,
    pub hit: vk::StridedDeviceAddressRegionKHR,
    _table: Buffer,
    device: Arc<Device>,
}

fn align(x: u64, a: u64) -> u64 {
    x.div_ceil(a.max(1)) * a.max(1)
}

impl RtPipeline {
    pub fn new(device: &Arc<Device>, layout: &PipelineLayout) -> Result<RtPipeline> {
        let Some(rt) = device.rt.as_ref() else {
            return Err(Error::BadInput(
                "the device was not made for the ray-tracing pipeline".into(),
            ));
        };
        let modules = [
            ShaderModule::new(device, "reference.rgen")?,
            ShaderModule::new(device, "reference.rmiss")?,
            ShaderModule::new(device, "reference.rchit")?,
        ];
        let stages = [
            (vk::ShaderStageFlags::RAYGEN_KHR, &modules[0]),
            (vk::ShaderStageFlags::MISS_KHR, &modules[1]),
            (vk::ShaderStageFlags::CLOSEST_HIT_KHR, &modules[2]),
        ]
        .map(|(stage, m)| {
            vk::PipelineShaderStageCreateInfo::default()
                .stage(stage)
                .module(m.raw)
                .name(ENTRY)
        });
        let general = |i: u32| {
            vk::RayTracingShaderGroupCreateInfoKHR::default()
                .ty(vk::RayTracingShaderGroupTypeKHR::GENERAL)
                .general_shader(i)
                .closest_hit_shader(vk::SHADER_UNUSED_KHR)
                .any_hit_shader(vk::SHADER_UNUSED_KHR)
                .intersection_shader(vk::SHADER_UNUSED_KHR)
        };
        let groups = [
            general(0),
            general(1),
            vk::RayTracingShaderGroupCreateInfoKHR::default()
                .ty(vk::RayTracingShaderGroupTypeKHR::TRIANGLES_HIT_GROUP)
                .general_shader(vk::SHADER_UNUSED_KHR)
                .closest_hit_shader(2)
                .any_hit_shader(vk::SHADER_UNUSED_KHR)
                .intersection_shader(vk::SHADER_UNUSED_KHR),
        ];
        // The ray-generation shader traces; nothing traces from a hit.
        let info = vk::RayTracingPipelineCreateInfoKHR::default()
            .stages(&stages)
            .groups(&groups)
            .max_pipeline_ray_recursion_depth(1)
            .layout(layout.raw);
        let raw = unsafe {
            rt.create_ray_tracing_pipelines(
                vk::DeferredOperationKHR::null(),
                vk::PipelineCache::null(),
                &[info],
                None,
            )
        }
        .map_err(|(_, e)| e)?[0];
        device.set_name(raw, "reference ray-tracing pipeline");

        let mut props = vk::PhysicalDeviceRayTracingPipelinePropertiesKHR::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut props);
        unsafe {
            device
                .instance
                .get_physical_device_properties2(device.physical, &mut props2)
        };
        let handle = props.shader_group_handle_size as u64;
        let stride = align(handle, props.shader_group_handle_alignment as u64);
        let base = props.shader_group_base_alignment.max(1) as u64;
        let handles = match unsafe { rt.get_ray_tracing_shader_group_handles(raw, 0, 3, (handle * 3) as usize) } {
            Ok(h) => h,
            Err(e) => {
                unsafe { device.raw.destroy_pipeline(raw, None) };
                return Err(e.into());
            }
        };
        // Three regions (raygen, miss, hit), each starting on the base alignment.
        let region = align(stride, base);
        let mut table = Buffer::new(
            device,
            "reference shader binding table",
            region * 3 + base,
            vk::BufferUsageFlags::SHADER_BINDING_TABLE_KHR | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS,
            MemoryLocation::CpuToGpu,
        )?;
        let address = unsafe {
            device
                .raw
                .get_buffer_device_address(&vk::BufferDeviceAddressInfo::default().buffer(table.raw))
        };
        let start = align(address, base);
        let skip = (start - address) as usize;
        for g in 0..3usize {
            let h = &handles[g * handle as usize..(g + 1) * handle as usize];
            table.write(skip + g * region as usize, h);
        }
        let at = |g: u64| vk::StridedDeviceAddressRegionKHR {
            device_address: start + g * region,
            stride,
            size: stride,
        };
        // One record a region, so size equals stride, as the ray-generation
        // region requires.
        Ok(RtPipeline {
            raw,
            raygen: at(0),
            miss: at(1),
            hit: at(2),
            _table: table,
            device: device.clone(),
        })
    }
}

impl Drop for RtPipeline {
    fn drop(&mut self) {
        unsafe { self.device.raw.destroy_pipeline(self.raw, None) };
    }
}
