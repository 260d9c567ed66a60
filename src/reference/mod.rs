//! The ray-traced reference: the same scene, camera, shading and bounce rule as
//! the rasterizer, with exact mirror reflections. A compute shader traces rays
//! through a BVH built on the CPU, so it runs on every Vulkan device (lavapipe
//! included); samples are jittered over each pixel and box-filtered.

pub mod accel;
pub mod bvh;
pub mod rt;

use crate::error::{Error, Result};
use crate::output::LinearImage;
use crate::render::bindings::*;
use crate::render::gpu::FrameData;
use crate::render::plan::FramePlan;
use crate::render::resources::SceneResources;
use crate::render::{bvh_bindings, scene_bindings, write_bvh, write_scene_set};
use crate::scene::Scene;
use crate::vk::image::memory_barrier;
use crate::vk::pipeline::{Pipeline, PipelineLayout, ShaderModule};
use crate::vk::{Buffer, Device};
use ash::vk;
use bvh::Bvh;
use bytemuck::{Pod, Zeroable};
use glam::{IVec4, Vec4};
use gpu_allocator::MemoryLocation;
use std::sync::Arc;

/// Most samples per pixel `reference` takes.
pub const MAX_SPP: u32 = 65536;
/// Samples traced per dispatch: keeps each submission short.
const SPP_PER_DISPATCH: u32 = 16;

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct GpuReference {
    size: IVec4,
    params: Vec4,
}
const _: () = assert!(size_of::<GpuReference>() == 32);

/// What traces the rays: a compute pipeline (BVH walk or ray queries) or a
/// ray-tracing pipeline.
enum Tracer {
    Compute(Pipeline),
    Rays(rt::RtPipeline),
}

/// A reference image and what it cost.
#[derive(Debug, Clone)]
pub struct Reference {
    pub image: LinearImage,
    pub triangles: usize,
    /// Wall time of the GPU work (all dispatches), in seconds.
    pub seconds: f64,
}

/// How the reference finds what a ray hits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// The compute shader walks the BVH itself: every Vulkan device.
    Compute,
    /// The compute shader asks the device's ray-query hardware (VK_KHR_ray_query)
    /// about an acceleration structure of the same triangles. The device must
    /// have been made with `DeviceOptions::ray_query`.
    RayQuery,
    /// A ray-tracing pipeline (VK_KHR_ray_tracing_pipeline) over the same
    /// acceleration structure; the device must have been made with
    /// `DeviceOptions::ray_tracing_pipeline`.
    RtPipeline,
}

impl Backend {
    pub const NAMES: &'static [&'static str] = &["compute", "ray-query", "rt-pipeline"];
    pub fn parse(s: &str) -> Option<Backend> {
        match s {
            "compute" => Some(Backend::Compute),
            "ray-query" => Some(Backend::RayQuery),
            "rt-pipeline" => Some(Backend::RtPipeline),
            _ => None,
        }
    }

    /// The device options this backend needs besides validation.
    pub fn device_options(self, validation: bool) -> crate::vk::DeviceOptions {
        crate::vk::DeviceOptions {
            validation,
            ray_query: self == Backend::RayQuery,
            ray_tracing_pipeline: self == Backend::RtPipeline,
        }
    }
}

/// Traces `scene` (at its current pose, `scene.render` width, height and
/// bounces) with `spp` samples per pixel.
pub fn render_reference(device: &Arc<Device>, scene: &Scene, spp: u32) -> Result<Reference> {
    render_reference_with(device, scene, spp, Backend::Compute)
}

pub fn render_reference_with(device: &Arc<Device>, scene: &Scene, spp: u32, backend: Backend) -> Result<Reference> {
    if spp == 0 || spp > MAX_SPP {
        return Err(Error::BadInput(format!(
            "--spp must be between 1 and {MAX_SPP}, got {spp}"
        )));
    }
    let (w, h) = (scene.render.width, scene.render.height);
    // Every storage buffer must fit the device's range; say which does not.
    let range = unsafe { device.instance.get_physical_device_properties(device.physical) }
        .limits
        .max_storage_buffer_range as u64;
    let triangles: usize = scene
        .objects
        .iter()
        .map(|o| scene.meshes[o.mesh].indices.len() / 3)
        .sum();
    for (what, bytes) in [
        (format!("the {w}x{h} image"), w as u64 * h as u64 * 16),
        (
            format!("the scene's {triangles} triangles"),
            triangles as u64 * size_of::<bvh::GpuTriangle>() as u64,
        ),
    ] {
        if bytes > range {
            return Err(Error::BadInput(format!(
                "{}: {what} take {bytes} bytes of storage buffer; this device allows {range} (maxStorageBufferRange)",
                scene.path.display()
            )));
        }
    }
    // The main pass's data only: camera, lights relative to the eye, materials.
    let mut plan = FramePlan::new(scene);
    plan.rounds.clear();
    let data = FrameData::build(scene, &plan);
    let resources = SceneResources::new(device, scene)?;
    let bvh = Bvh::build(scene, scene.camera.eye);
    let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
    let frame = Buffer::with_data(
        device,
        "reference frame",
        bytemuck::bytes_of(&data.frame),
        vk::BufferUsageFlags::UNIFORM_BUFFER,
    )?;
    let passes = Buffer::with_data(device, "reference passes", bytemuck::cast_slice(&data.passes), storage)?;
    let draws = Buffer::with_data(
        device,
        "reference materials",
        bytemuck::cast_slice(&data.draws),
        storage,
    )?;
    let nodes = Buffer::with_data(device, "bvh nodes", bytemuck::cast_slice(&bvh.nodes), storage)?;
    let tris = Buffer::with_data(device, "bvh triangles", bytemuck::cast_slice(&bvh.triangles), storage)?;
    let pixel_bytes = w as u64 * h as u64 * 16;
    let output = Buffer::new(
        device,
        "reference pixels",
        pixel_bytes,
        storage | vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )?;
    // One uniform block per dispatch, at offsets the device accepts.
    let align = unsafe { device.instance.get_physical_device_properties(device.physical) }
        .limits
        .min_uniform_buffer_offset_alignment
        .max(size_of::<GpuReference>() as u64);
    let dispatches = spp.div_ceil(SPP_PER_DISPATCH);
    let mut params = Buffer::new(
        device,
        "reference parameters",
        align * dispatches as u64,
        vk::BufferUsageFlags::UNIFORM_BUFFER,
        MemoryLocation::CpuToGpu,
    )?;
    for d in 0..dispatches {
        let block = GpuReference {
            size: IVec4::new(
                w as i32,
                h as i32,
                SPP_PER_DISPATCH.min(spp - d * SPP_PER_DISPATCH) as i32,
                scene.render.bounces as i32,
            ),
            params: Vec4::new(0.0, (d * SPP_PER_DISPATCH) as f32, 0.0, 0.0),
        };
        params.write((align * d as u64) as usize, bytemuck::bytes_of(&block));
    }

    let stages = match backend {
        Backend::RtPipeline => vk::ShaderStageFlags::RAYGEN_KHR,
        _ => vk::ShaderStageFlags::COMPUTE,
    };
    // Where the tracing runs, for barriers and binding.
    let (stage, bind_point) = match backend {
        Backend::RtPipeline => (
            vk::PipelineStageFlags::RAY_TRACING_SHADER_KHR,
            vk::PipelineBindPoint::RAY_TRACING_KHR,
        ),
        _ => (vk::PipelineStageFlags::COMPUTE_SHADER, vk::PipelineBindPoint::COMPUTE),
    };
    let mut bindings = scene_bindings(stages);
    let extra = |b: u32, ty: vk::DescriptorType| {
        vk::DescriptorSetLayoutBinding::default()
            .binding(b)
            .descriptor_type(ty)
            .descriptor_count(1)
            .stage_flags(stages)
    };
    bindings.extend(bvh_bindings(stages));
    bindings.push(extra(BINDING_OUTPUT, vk::DescriptorType::STORAGE_BUFFER));
    bindings.push(extra(BINDING_REFERENCE, vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC));
    let accel = match backend {
        Backend::Compute => None,
        Backend::RayQuery | Backend::RtPipeline => {
            if !device.info.dynamic_indexing {
                return Err(Error::BadInput(format!(
                    "{}: the hardware reference paths need dynamic indexing of textures",
                    device.info.name
                )));
            }
            bindings.push(extra(BINDING_TLAS, vk::DescriptorType::ACCELERATION_STRUCTURE_KHR));
            Some(accel::Accel::build(device, &bvh)?)
        }
    };
    let layout = PipelineLayout::new(device, "reference layout", &bindings, 0)?;
    let tracer = match (backend, device.info.dynamic_indexing) {
        (Backend::RtPipeline, _) => Tracer::Rays(rt::RtPipeline::new(device, &layout)?),
        (b, dynamic) => {
            let shader = match (b, dynamic) {
                (Backend::RayQuery, _) => "reference_rq.comp",
                (_, true) => "reference.comp",
                (_, false) => "reference_static.comp",
            };
            let module = ShaderModule::new(device, shader)?;
            Tracer::Compute(Pipeline::compute(device, "reference", &module, &layout)?)
        }
    };

    let sizes = [
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::UNIFORM_BUFFER,
            descriptor_count: 1,
        },
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC,
            descriptor_count: 1,
        },
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::STORAGE_BUFFER,
            descriptor_count: 5,
        },
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
            descriptor_count: MAX_TEXTURES + 2 + MAX_PROBES,
        },
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::ACCELERATION_STRUCTURE_KHR,
            descriptor_count: 1,
        },
    ];
    let pool = unsafe {
        device.raw.create_descriptor_pool(
            &vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes),
            None,
        )
    }?;
    // From here on the pool must be destroyed whatever happens.
    let result = (|| {
        let layouts = [layout.set_layout];
        let set = unsafe {
            device.raw.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(pool)
                    .set_layouts(&layouts),
            )
        }?[0];
        let probes = vec![resources.black_cube.1; MAX_PROBES as usize];
        write_scene_set(device, set, &resources, [&frame, &passes, &draws], &probes);
        let buf = |b: &Buffer, range: u64| {
            [vk::DescriptorBufferInfo {
                buffer: b.raw,
                offset: 0,
                range,
            }]
        };
        write_bvh(device, set, &nodes, &tris);
        let o = buf(&output, vk::WHOLE_SIZE);
        let p = buf(&params, size_of::<GpuReference>() as u64);
        let wr = |b: u32, ty: vk::DescriptorType| {
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(b)
                .descriptor_type(ty)
        };
        let writes = [
            wr(BINDING_OUTPUT, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&o),
            wr(BINDING_REFERENCE, vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC).buffer_info(&p),
        ];
        unsafe { device.raw.update_descriptor_sets(&writes, &[]) };
        if let Some(a) = &accel {
            let tlas = [a.tlas];
            let mut info = vk::WriteDescriptorSetAccelerationStructureKHR::default().acceleration_structures(&tlas);
            let mut write = wr(BINDING_TLAS, vk::DescriptorType::ACCELERATION_STRUCTURE_KHR).push_next(&mut info);
            write.descriptor_count = 1;
            unsafe { device.raw.update_descriptor_sets(&[write], &[]) };
        }

        let start = std::time::Instant::now();
        device.submit_and_wait("reference: clear", |cmd| {
            unsafe { device.raw.cmd_fill_buffer(cmd, output.raw, 0, vk::WHOLE_SIZE, 0) };
            Ok(())
        })?;
        for d in 0..dispatches {
            device.submit_and_wait("reference: trace", |cmd| {
                let raw = &device.raw;
                unsafe {
                    // The clear, or the last dispatch's sums, before this one adds to them.
                    memory_barrier(
                        device,
                        cmd,
                        (
                            vk::PipelineStageFlags::TRANSFER | stage,
                            vk::AccessFlags::TRANSFER_WRITE | vk::AccessFlags::SHADER_WRITE,
                        ),
                        (stage, vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE),
                    );
                    let offsets = [(align * d as u64) as u32];
                    match (&tracer, device.rt.as_ref()) {
                        (Tracer::Rays(p), Some(ext)) => {
                            raw.cmd_bind_pipeline(cmd, bind_point, p.raw);
                            raw.cmd_bind_descriptor_sets(cmd, bind_point, layout.raw, 0, &[set], &offsets);
                            ext.cmd_trace_rays(cmd, &p.raygen, &p.miss, &p.hit, &Default::default(), w, h, 1)
                        }
                        (Tracer::Compute(p), _) => {
                            raw.cmd_bind_pipeline(cmd, bind_point, p.raw);
                            raw.cmd_bind_descriptor_sets(cmd, bind_point, layout.raw, 0, &[set], &offsets);
                            raw.cmd_dispatch(cmd, w.div_ceil(8), h.div_ceil(8), 1)
                        }
                        (Tracer::Rays(_), None) => {
                            return Err(Error::BadInput(
                                "the device was not made for the ray-tracing pipeline".into(),
                            ))
                        }
                    }
                    // The sums are read by the host after the fence.
                    memory_barrier(
                        device,
                        cmd,
                        (stage, vk::AccessFlags::SHADER_WRITE),
                        (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
                    );
                }
                Ok(())
            })?;
        }
        let seconds = start.elapsed().as_secs_f64();
        let sums: Vec<f32> = bytemuck::pod_collect_to_vec(output.mapped());
        let rgb = sums
            .chunks_exact(4)
            .map(|p| {
                let n = p[3].max(1.0);
                [p[0] / n, p[1] / n, p[2] / n]
            })
            .collect();
        Ok(Reference {
            image: LinearImage {
                width: w,
                height: h,
                rgb,
            },
            triangles: bvh.triangles.len(),
            seconds,
        })
    })();
    unsafe { device.raw.destroy_descriptor_pool(pool, None) };
    result
}
