//! The ray-traced reference: the judge. The same scene, camera, shading and
//! bounce rule as the rasterizer, with exact mirror reflections, standing on
//! `gpu_scene` alone (never on the technique it judges). A compute shader walks
//! the BVH, so it runs on every Vulkan device (lavapipe included); the hardware
//! paths ask ray queries or a ray-tracing pipeline about the same triangles.
//! Samples are jittered over each pixel and box-filtered.

use crate::error::{Error, Result};
use crate::gpu_scene::bindings::*;
use crate::gpu_scene::bvh::{Bvh, BvhBuffers, GpuTriangle};
use crate::gpu_scene::view::{FrameUniforms, GpuView};
use crate::gpu_scene::{scene_set_bindings, write_scene_set, GpuScene, SceneSetInputs};
use crate::output::LinearImage;
use crate::scene::Scene;
use crate::vk::accel::Accel;
use crate::vk::pipeline::{Pipeline, PipelineLayout, ShaderModule};
use crate::vk::rt_pipeline::{RtPipeline, RtShaders};
use crate::vk::timing::Timestamps;
use crate::vk::{Binding, Buffer, Cmd, DescriptorPool, DescriptorSetLayout, Device, DeviceOptions, SetWriter};
use ash::vk;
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

/// A reference image and what it cost.
#[derive(Debug, Clone)]
pub struct Reference {
    pub image: LinearImage,
    /// Per pixel (row-major), the fraction of samples whose first hit is a
    /// mirror: the mask of mirror pixels the benchmark's in-mirror error uses.
    pub mirror_coverage: Vec<f32>,
    pub triangles: usize,
    /// Wall time of the GPU work (all dispatches), in seconds.
    pub seconds: f64,
    /// GPU time of the dispatches, from timestamps around each (None: the
    /// queue has no timestamps).
    pub gpu_ms: Option<f64>,
}

impl Reference {
    /// The pixels most of whose samples first hit a mirror, white on black.
    pub fn mirror_mask(&self) -> image::RgbImage {
        let (w, h) = (self.image.width, self.image.height);
        image::RgbImage::from_fn(w, h, |x, y| {
            let c = self.mirror_coverage[(y * w + x) as usize];
            image::Rgb(if c >= 0.5 { [255; 3] } else { [0; 3] })
        })
    }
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
    pub fn device_options(self, validation: bool) -> DeviceOptions {
        DeviceOptions {
            validation,
            ray_query: self == Backend::RayQuery,
            ray_tracing_pipeline: self == Backend::RtPipeline,
            ..Default::default()
        }
    }

    pub fn describe(self) -> &'static str {
        match self {
            Backend::Compute => "compute BVH",
            Backend::RayQuery => "hardware ray queries",
            Backend::RtPipeline => "ray-tracing pipeline",
        }
    }

    /// The stages that trace, and where their pipeline binds.
    fn stages(self) -> (vk::ShaderStageFlags, vk::PipelineStageFlags, vk::PipelineBindPoint) {
        match self {
            Backend::RtPipeline => (
                vk::ShaderStageFlags::RAYGEN_KHR,
                vk::PipelineStageFlags::RAY_TRACING_SHADER_KHR,
                vk::PipelineBindPoint::RAY_TRACING_KHR,
            ),
            _ => (
                vk::ShaderStageFlags::COMPUTE,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::PipelineBindPoint::COMPUTE,
            ),
        }
    }
}

/// Traces `scene` (at its current pose, `scene.render` width, height and
/// bounces) with `spp` samples per pixel through the compute BVH.
pub fn render_reference(device: &Arc<Device>, scene: &Scene, spp: u32) -> Result<Reference> {
    render_reference_with(device, scene, spp, Backend::Compute)
}

/// Refuses sample counts and sizes the device cannot trace, naming the limit.
fn check_sizes(device: &Device, scene: &Scene, spp: u32) -> Result<()> {
    if spp == 0 || spp > MAX_SPP {
        return Err(Error::BadInput(format!(
            "--spp must be between 1 and {MAX_SPP}, got {spp}"
        )));
    }
    let (w, h) = (scene.render.width, scene.render.height);
    let range = device.info.max_storage_buffer_range as u64;
    let triangles: usize = scene
        .objects
        .iter()
        .map(|o| scene.meshes[o.mesh].indices.len() / 3)
        .sum();
    for (what, bytes) in [
        (format!("the {w}x{h} image"), w as u64 * h as u64 * 16),
        (
            format!("the scene's {triangles} triangles"),
            triangles as u64 * size_of::<GpuTriangle>() as u64,
        ),
    ] {
        if bytes > range {
            return Err(Error::BadInput(format!(
                "{}: {what} take {bytes} bytes of storage buffer; this device allows {range} (maxStorageBufferRange)",
                scene.path.display()
            )));
        }
    }
    Ok(())
}

/// What traces the rays: a compute pipeline (BVH walk or ray queries) or a
/// ray-tracing pipeline, and the acceleration structure of the hardware paths.
struct Tracer {
    compute: Option<Pipeline>,
    rays: Option<RtPipeline>,
    accel: Option<Accel>,
}

impl Tracer {
    fn new(device: &Arc<Device>, backend: Backend, layout: &PipelineLayout, bvh: &Bvh) -> Result<Tracer> {
        let accel = match backend {
            Backend::Compute => None,
            Backend::RayQuery | Backend::RtPipeline => Some(Accel::build(device, &bvh.corners())?),
        };
        let (compute, rays) = match backend {
            Backend::RtPipeline => {
                let raygen = ShaderModule::new(device, "reference.rgen")?;
                let miss = ShaderModule::new(device, "reference.rmiss")?;
                let closest_hit = ShaderModule::new(device, "reference.rchit")?;
                let shaders = RtShaders {
                    raygen: &raygen,
                    miss: &miss,
                    closest_hit: &closest_hit,
                };
                (None, Some(RtPipeline::new(device, "reference rays", &shaders, layout)?))
            }
            b => {
                let shader = match (b, device.info.dynamic_indexing) {
                    (Backend::RayQuery, _) => "reference_rq.comp",
                    (_, true) => "reference.comp",
                    (_, false) => "reference_static.comp",
                };
                let module = ShaderModule::new(device, shader)?;
                (Some(Pipeline::compute(device, "reference", &module, layout)?), None)
            }
        };
        Ok(Tracer { compute, rays, accel })
    }

    /// Records one dispatch (or launch) over the `w` x `h` pixels.
    fn record(
        &self,
        cmd: &Cmd<'_>,
        bind_point: vk::PipelineBindPoint,
        layout: &PipelineLayout,
        sets: &[vk::DescriptorSet],
        offset: u32,
        (w, h): (u32, u32),
    ) {
        if let Some(p) = &self.rays {
            cmd.bind_pipeline(bind_point, &p.pipeline);
            cmd.bind_sets(bind_point, layout, 0, sets, &[offset]);
            p.trace(cmd, w, h);
        } else if let Some(p) = &self.compute {
            cmd.bind_pipeline(bind_point, p);
            cmd.bind_sets(bind_point, layout, 0, sets, &[offset]);
            cmd.dispatch(w.div_ceil(REFERENCE_LOCAL_SIZE), h.div_ceil(REFERENCE_LOCAL_SIZE), 1);
        }
    }
}

/// The reference's per-image buffers: the frame's uniforms and main view, the
/// BVH, the summed output pixels and one parameter block per dispatch.
struct Inputs {
    frame_uniforms: Buffer,
    views: Buffer,
    bvh: BvhBuffers,
    output: Buffer,
    params: Buffer,
    /// Bytes between parameter blocks (the device's uniform offset alignment).
    stride: u64,
    dispatches: u32,
}

impl Inputs {
    fn new(device: &Arc<Device>, scene: &Scene, bvh: &Bvh, spp: u32) -> Result<Inputs> {
        let (w, h) = (scene.render.width, scene.render.height);
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let stride = device
            .info
            .min_uniform_buffer_offset_alignment
            .max(size_of::<GpuReference>() as u64);
        let dispatches = spp.div_ceil(SPP_PER_DISPATCH);
        let mut params = Buffer::new(
            device,
            "reference parameters",
            stride * dispatches as u64,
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
            params.write((stride * d as u64) as usize, bytemuck::bytes_of(&block));
        }
        Ok(Inputs {
            frame_uniforms: Buffer::with_data(
                device,
                "reference frame uniforms",
                bytemuck::bytes_of(&FrameUniforms::new(scene)),
                vk::BufferUsageFlags::UNIFORM_BUFFER,
            )?,
            views: Buffer::with_data(
                device,
                "reference views",
                bytemuck::bytes_of(&GpuView::main(scene)),
                storage,
            )?,
            bvh: BvhBuffers::new(device, "reference bvh", bvh)?,
            output: Buffer::new(
                device,
                "reference pixels",
                w as u64 * h as u64 * 16,
                storage | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?,
            params,
            stride,
            dispatches,
        })
    }
}

impl Inputs {
    /// Points set 0 at the scene and these buffers, set 1 at the output, the
    /// parameters and (hardware paths) the top-level acceleration structure.
    fn write_sets(&self, device: &Device, gpu: &GpuScene, tracer: &Tracer, [scene_set, own]: [vk::DescriptorSet; 2]) {
        let scene_inputs = SceneSetInputs {
            frame_uniforms: &self.frame_uniforms,
            views: &self.views,
            bvh: Some(&self.bvh),
        };
        write_scene_set(device, scene_set, gpu, &scene_inputs);
        let mut writer = SetWriter::new(own)
            .buffer(BINDING_OUTPUT, vk::DescriptorType::STORAGE_BUFFER, &self.output)
            .buffer_range(
                BINDING_REFERENCE,
                vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC,
                &self.params,
                size_of::<GpuReference>() as u64,
            );
        if let Some(a) = &tracer.accel {
            writer = writer.acceleration_structure(BINDING_TLAS, a.tlas.raw);
        }
        writer.write(device);
    }
}

/// Set 1 of the reference: output, parameters, and the TLAS on hardware paths.
fn reference_set_bindings(stages: vk::ShaderStageFlags, hardware: bool) -> Vec<Binding> {
    let mut b = vec![
        Binding::new(BINDING_OUTPUT, vk::DescriptorType::STORAGE_BUFFER, 1, stages),
        Binding::new(BINDING_REFERENCE, vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC, 1, stages),
    ];
    if hardware {
        b.push(Binding::new(
            BINDING_TLAS,
            vk::DescriptorType::ACCELERATION_STRUCTURE_KHR,
            1,
            stages,
        ));
    }
    b
}

pub fn render_reference_with(device: &Arc<Device>, scene: &Scene, spp: u32, backend: Backend) -> Result<Reference> {
    check_sizes(device, scene, spp)?;
    if backend != Backend::Compute && !device.info.dynamic_indexing {
        return Err(Error::BadInput(format!(
            "{}: the hardware reference paths need dynamic indexing of textures",
            device.info.name
        )));
    }
    let (stages, stage, bind_point) = backend.stages();
    let gpu = GpuScene::new(device, scene)?;
    let bvh = Bvh::build(scene, scene.camera.eye);
    let inputs = Inputs::new(device, scene, &bvh, spp)?;
    let set_layouts = [
        DescriptorSetLayout::new(device, "reference scene set", &scene_set_bindings(stages, true))?,
        DescriptorSetLayout::new(
            device,
            "reference set",
            &reference_set_bindings(stages, backend != Backend::Compute),
        )?,
    ];
    let layout = PipelineLayout::new(device, "reference layout", &[&set_layouts[0], &set_layouts[1]], 0)?;
    let tracer = Tracer::new(device, backend, &layout, &bvh)?;
    let (_pool, allocated) =
        DescriptorPool::with_sets(device, "reference sets", &[(&set_layouts[0], 1), (&set_layouts[1], 1)])?;
    let sets = [allocated[0][0], allocated[1][0]];
    inputs.write_sets(device, &gpu, &tracer, sets);

    let start = std::time::Instant::now();
    let (w, h) = (scene.render.width, scene.render.height);
    device.submit_and_wait("reference: clear", |cmd| {
        cmd.fill_buffer(&inputs.output, 0);
        Ok(())
    })?;
    let timestamps = Timestamps::new(device, "reference timestamps", 2)?;
    let mut gpu_ns = 0.0;
    for d in 0..inputs.dispatches {
        device.submit_and_wait("reference: trace", |cmd| {
            if let Some(t) = &timestamps {
                t.reset(cmd);
                t.stamp(cmd, 0);
            }
            // The clear, or the last dispatch's sums, before this one adds to them.
            cmd.memory_barrier(
                (
                    vk::PipelineStageFlags::TRANSFER | stage,
                    vk::AccessFlags::TRANSFER_WRITE | vk::AccessFlags::SHADER_WRITE,
                ),
                (stage, vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE),
            );
            let offset = (inputs.stride * d as u64) as u32;
            tracer.record(cmd, bind_point, &layout, &sets, offset, (w, h));
            if let Some(t) = &timestamps {
                t.stamp(cmd, 1);
                t.copy_results(cmd, 2);
            }
            // The sums are read by the host after the submission completes.
            cmd.memory_barrier(
                (stage, vk::AccessFlags::SHADER_WRITE),
                (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
            );
            Ok(())
        })?;
        if let Some(t) = &timestamps {
            gpu_ns += t.read(2)[1];
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    let sums: Vec<f32> = bytemuck::pod_collect_to_vec(inputs.output.mapped());
    let n = spp as f32;
    let rgb = sums.chunks_exact(4).map(|p| [p[0] / n, p[1] / n, p[2] / n]).collect();
    let mirror_coverage = sums.chunks_exact(4).map(|p| p[3] / n).collect();
    let image = LinearImage {
        width: w,
        height: h,
        rgb,
    };
    image.check_finite(&format!("the reference ({w}x{h}, {spp} spp)"))?;
    Ok(Reference {
        image,
        mirror_coverage,
        triangles: bvh.triangles.len(),
        seconds,
        gpu_ms: timestamps.map(|_| gpu_ns / 1e6),
    })
}
