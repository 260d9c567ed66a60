//! A ray-tracing pipeline (VK_KHR_ray_tracing_pipeline) of one ray-generation,
//! one miss and one triangle closest-hit shader, with its shader binding table.

use super::command::Cmd;
use super::pipeline::{Pipeline, PipelineLayout, ShaderModule, ENTRY};
use super::{Buffer, Device};
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

pub struct RtPipeline {
    pub pipeline: Pipeline,
    raygen: vk::StridedDeviceAddressRegionKHR,
    miss: vk::StridedDeviceAddressRegionKHR,
    hit: vk::StridedDeviceAddressRegionKHR,
    _table: Buffer,
}

fn align(x: u64, a: u64) -> u64 {
    x.div_ceil(a.max(1)) * a.max(1)
}

/// The three shaders of the pipeline.
pub struct RtShaders<'a> {
    pub raygen: &'a ShaderModule,
    pub miss: &'a ShaderModule,
    pub closest_hit: &'a ShaderModule,
}

impl RtPipeline {
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        shaders: &RtShaders<'_>,
        layout: &PipelineLayout,
    ) -> Result<RtPipeline> {
        let Some(rt) = device.rt.as_ref() else {
            return Err(Error::BadInput(
                "the device was not made for the ray-tracing pipeline".into(),
            ));
        };
        let stages = [
            (vk::ShaderStageFlags::RAYGEN_KHR, shaders.raygen),
            (vk::ShaderStageFlags::MISS_KHR, shaders.miss),
            (vk::ShaderStageFlags::CLOSEST_HIT_KHR, shaders.closest_hit),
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
        // SAFETY: every array the create info points to outlives the call.
        let raw = unsafe {
            rt.create_ray_tracing_pipelines(
                vk::DeferredOperationKHR::null(),
                vk::PipelineCache::null(),
                &[info],
                None,
            )
        }
        .map_err(|(_, e)| e)?[0];
        // Owned at once: a failure below (the table) retires it.
        let pipeline = Pipeline::from_raw(device, raw, name);

        let (table, [raygen, miss, hit]) = shader_binding_table(device, rt, raw, name)?;
        Ok(RtPipeline {
            pipeline,
            raygen,
            miss,
            hit,
            _table: table,
        })
    }

    /// Launches `width` x `height` rays (the pipeline and its sets bound).
    pub fn trace(&self, cmd: &Cmd<'_>, width: u32, height: u32) {
        if let Some(rt) = cmd.device().rt.as_ref() {
            // SAFETY: recording with this pipeline bound; the table is alive.
            unsafe {
                rt.cmd_trace_rays(
                    cmd.raw,
                    &self.raygen,
                    &self.miss,
                    &self.hit,
                    &Default::default(),
                    width,
                    height,
                    1,
                )
            };
        }
    }
}

/// The table of the three groups' handles (raygen, miss, hit), each region on
/// the base alignment, and the regions that point into it.
fn shader_binding_table(
    device: &Arc<Device>,
    rt: &ash::khr::ray_tracing_pipeline::Device,
    raw: vk::Pipeline,
    name: &str,
) -> Result<(Buffer, [vk::StridedDeviceAddressRegionKHR; 3])> {
    let mut props = vk::PhysicalDeviceRayTracingPipelinePropertiesKHR::default();
    device.query_properties(&mut props);
    let handle = props.shader_group_handle_size as u64;
    let stride = align(handle, props.shader_group_handle_alignment as u64);
    let base = props.shader_group_base_alignment.max(1) as u64;
    // SAFETY: the pipeline has three groups.
    let handles = unsafe { rt.get_ray_tracing_shader_group_handles(raw, 0, 3, (handle * 3) as usize) }?;
    // Three regions (raygen, miss, hit), each starting on the base alignment.
    let region = align(stride, base);
    let mut table = Buffer::new(
        device,
        &format!("{name} shader binding table"),
        region * 3 + base,
        vk::BufferUsageFlags::SHADER_BINDING_TABLE_KHR | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS,
        MemoryLocation::CpuToGpu,
    )?;
    let address = table.device_address();
    let start = align(address, base);
    let skip = (start - address) as usize;
    for g in 0..3usize {
        let h = &handles[g * handle as usize..(g + 1) * handle as usize];
        table.write(skip + g * region as usize, h);
    }
    // One record a region, so size equals stride, as the ray-generation
    // region requires.
    let at = |g: u64| vk::StridedDeviceAddressRegionKHR {
        device_address: start + g * region,
        stride,
        size: stride,
    };
    Ok((table, [at(0), at(1), at(2)]))
}
