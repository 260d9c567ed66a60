//! The renderer: plans a frame, fills the GPU's per-frame data, records the
//! probe faces and the main pass, and reads the picture back.

pub mod bindings;
pub mod camera;
pub mod gpu;
pub mod main_pass;
pub mod pass;
pub mod plan;
pub mod probe;
pub mod resources;

use crate::error::{Error, Result};
use crate::scene::Scene;
use crate::vk::pipeline::PipelineLayout;
use crate::vk::{Buffer, Device};
use ash::vk;
use bindings::*;
use gpu::FrameData;
use main_pass::MainTarget;
use pass::{Shaders, ViewInputs, ViewPipelines, PUSH_CONSTANT_BYTES};
use plan::FramePlan;
use probe::ProbeTargets;
use resources::SceneResources;
use std::sync::Arc;

/// A rendered frame: linear RGBA f32 at the supersampled size, rows top to bottom.
#[derive(Debug, Clone)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<f32>,
    /// Probe faces rendered for this frame.
    pub faces_rendered: usize,
}

pub struct Renderer {
    device: Arc<Device>,
    plan: FramePlan,
    probes: ProbeTargets,
    main: MainTarget,
    // Field order is drop order; every Vulkan object below is destroyed before
    // the Arc<Device> it holds is released.
    _descriptor_pool: DescriptorPool,
    /// Descriptor set of the main pass: the probes' cube views in the probe slots.
    main_set: vk::DescriptorSet,
    /// Descriptor set of the probe faces: placeholders in the probe slots, since
    /// with one bounce a mirror seen by a probe shows the environment, and a
    /// probe must never be bound while it is being rendered.
    probe_set: vk::DescriptorSet,
    frame_buffer: Buffer,
    pass_buffer: Buffer,
    draw_buffer: Buffer,
    main_pipelines: ViewPipelines,
    probe_pipelines: ViewPipelines,
    layout: PipelineLayout,
    _shaders: Shaders,
    resources: SceneResources,
}

struct DescriptorPool {
    raw: vk::DescriptorPool,
    device: Arc<Device>,
}

impl Drop for DescriptorPool {
    fn drop(&mut self) {
        unsafe { self.device.raw.destroy_descriptor_pool(self.raw, None) };
    }
}

fn gib(bytes: u64) -> String {
    format!("{:.2} GiB", bytes as f64 / (1u64 << 30) as f64)
}

/// Refuses sizes this device cannot hold before anything is allocated.
fn check_limits(device: &Device, scene: &Scene, plan: &FramePlan) -> Result<()> {
    let info = &device.info;
    let r = &scene.render;
    let file = scene.path.display();
    if r.cube_size > info.max_image_dimension_cube
        || r.cube_size > info.max_framebuffer_width.min(info.max_framebuffer_height)
    {
        return Err(Error::BadInput(format!(
            "{}: cube_size {} is above this device's limit {} (maxImageDimensionCube {}, maxFramebufferWidth/Height {}/{})",
            r.origin.cube_size,
            r.cube_size,
            info.max_image_dimension_cube.min(info.max_framebuffer_width.min(info.max_framebuffer_height)),
            info.max_image_dimension_cube,
            info.max_framebuffer_width,
            info.max_framebuffer_height
        )));
    }
    let limit_2d = info
        .max_image_dimension_2d
        .min(info.max_framebuffer_width)
        .min(info.max_framebuffer_height);
    for (side, what, origin) in [
        (r.width, "width", &r.origin.width),
        (r.height, "height", &r.origin.height),
    ] {
        if side * r.ssaa > limit_2d {
            return Err(Error::BadInput(format!(
                "{origin}: {what} {side} x ssaa {} = {} is above this device's largest image side {limit_2d}",
                r.ssaa,
                side * r.ssaa
            )));
        }
    }
    if plan.probes.len() > MAX_PROBES as usize {
        return Err(Error::BadInput(format!(
            "{file}: {} mirrors need a probe each; at most {MAX_PROBES} are supported",
            plan.probes.len()
        )));
    }
    if scene.textures.len() > MAX_TEXTURES as usize {
        return Err(Error::BadInput(format!(
            "{file}: the scene uses {} textures; at most {MAX_TEXTURES} are supported",
            scene.textures.len()
        )));
    }
    if scene.lights.len() > MAX_LIGHTS as usize {
        return Err(Error::BadInput(format!(
            "{file}: the scene has {} lights; at most {MAX_LIGHTS} are supported",
            scene.lights.len()
        )));
    }
    // Memory the render targets need, against the largest device-local heap:
    // half of it, to leave room for everything else the device holds.
    let cube = r.cube_size as u64 * r.cube_size as u64;
    let probes = plan.probes.len() as u64 * cube * 6 * 8 + if plan.probes.is_empty() { 0 } else { cube * 4 };
    let main = (r.width * r.ssaa) as u64 * (r.height * r.ssaa) as u64 * (16 + 4 + 16);
    let props = unsafe { device.instance.get_physical_device_memory_properties(device.physical) };
    let heap = props.memory_heaps[..props.memory_heap_count as usize]
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .max()
        .unwrap_or(0);
    if probes + main > heap / 2 {
        return Err(Error::BadInput(format!(
            "{file}: the render targets need {} ({} for {} probes of cube_size {}, {} for the {}x{} image at ssaa {}), more than half of this device's {} of memory",
            gib(probes + main),
            gib(probes),
            plan.probes.len(),
            r.cube_size,
            gib(main),
            r.width,
            r.height,
            r.ssaa,
            gib(heap)
        )));
    }
    Ok(())
}

impl Renderer {
    /// Uploads the scene and creates every target and pipeline its frames need.
    pub fn new(device: &Arc<Device>, scene: &Scene) -> Result<Renderer> {
        let plan = FramePlan::new(scene);
        check_limits(device, scene, &plan)?;
        let resources = SceneResources::new(device, scene)?;
        let names: Vec<String> = plan
            .probes
            .iter()
            .map(|p| scene.objects[p.reflector].name.clone())
            .collect();
        let probes = ProbeTargets::new(device, scene.render.cube_size, &names)?;
        let main = MainTarget::new(
            device,
            scene.render.width * scene.render.ssaa,
            scene.render.height * scene.render.ssaa,
        )?;

        let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let binding = |b: u32, ty: vk::DescriptorType, count: u32| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(ty)
                .descriptor_count(count)
                .stage_flags(stages)
        };
        let sampler = vk::DescriptorType::COMBINED_IMAGE_SAMPLER;
        let bindings = [
            binding(BINDING_FRAME, vk::DescriptorType::UNIFORM_BUFFER, 1),
            binding(BINDING_PASSES, vk::DescriptorType::STORAGE_BUFFER, 1),
            binding(BINDING_DRAWS, vk::DescriptorType::STORAGE_BUFFER, 1),
            binding(BINDING_TEXTURES, sampler, MAX_TEXTURES),
            binding(BINDING_ENV_CUBE, sampler, 1),
            binding(BINDING_ENV_EQUIRECT, sampler, 1),
            binding(BINDING_PROBES, sampler, MAX_PROBES),
        ];
        let layout = PipelineLayout::new(device, "scene layout", &bindings, PUSH_CONSTANT_BYTES)?;
        let shaders = Shaders::new(device)?;
        let main_pipelines = ViewPipelines::new(
            device,
            "main",
            &shaders,
            &layout,
            &main.render_pass,
            vk::FrontFace::COUNTER_CLOCKWISE,
        )?;
        let probe_pipelines = ViewPipelines::new(
            device,
            "probe",
            &shaders,
            &layout,
            &probes.render_pass,
            vk::FrontFace::CLOCKWISE,
        )?;

        let data = FrameData::build(scene, &plan);
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let frame_buffer = Buffer::with_data(
            device,
            "frame uniforms",
            bytemuck::bytes_of(&data.frame),
            vk::BufferUsageFlags::UNIFORM_BUFFER,
        )?;
        let pass_buffer = Buffer::with_data(device, "passes", bytemuck::cast_slice(&data.passes), storage)?;
        let draw_buffer = Buffer::with_data(device, "draws", bytemuck::cast_slice(&data.draws), storage)?;

        let sets = 2;
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::UNIFORM_BUFFER,
                descriptor_count: sets,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_BUFFER,
                descriptor_count: 2 * sets,
            },
            vk::DescriptorPoolSize {
                ty: sampler,
                descriptor_count: (MAX_TEXTURES + 2 + MAX_PROBES) * sets,
            },
        ];
        let raw_pool = unsafe {
            device.raw.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(sets)
                    .pool_sizes(&sizes),
                None,
            )
        }?;
        let descriptor_pool = DescriptorPool {
            raw: raw_pool,
            device: device.clone(),
        };
        let set_layouts = [layout.set_layout, layout.set_layout];
        let allocated = unsafe {
            device.raw.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(raw_pool)
                    .set_layouts(&set_layouts),
            )
        }?;
        let (main_set, probe_set) = (allocated[0], allocated[1]);
        device.set_name(main_set, "main pass set");
        device.set_name(probe_set, "probe face set");

        let renderer = Renderer {
            device: device.clone(),
            plan,
            probes,
            main,
            _descriptor_pool: descriptor_pool,
            main_set,
            probe_set,
            frame_buffer,
            pass_buffer,
            draw_buffer,
            main_pipelines,
            probe_pipelines,
            layout,
            _shaders: shaders,
            resources,
        };
        renderer.write_set(main_set, true);
        renderer.write_set(probe_set, false);
        Ok(renderer)
    }

    fn write_set(&self, set: vk::DescriptorSet, with_probes: bool) {
        let res = &self.resources;
        let read_only = vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL;
        let image = |view: vk::ImageView, sampler: vk::Sampler| vk::DescriptorImageInfo {
            sampler,
            image_view: view,
            image_layout: read_only,
        };
        let buf = |b: &Buffer| {
            [vk::DescriptorBufferInfo {
                buffer: b.raw,
                offset: 0,
                range: vk::WHOLE_SIZE,
            }]
        };
        let frame = buf(&self.frame_buffer);
        let passes = buf(&self.pass_buffer);
        let draws = buf(&self.draw_buffer);
        let textures: Vec<_> = (0..MAX_TEXTURES as usize)
            .map(|i| image(res.textures.get(i).map_or(res.white.1, |t| t.1), res.repeat_sampler.raw))
            .collect();
        let env_cube = [image(res.env_cube.1, res.clamp_sampler.raw)];
        let env_equirect = [image(res.env_equirect.1, res.equirect_sampler.raw)];
        let probes: Vec<_> = (0..MAX_PROBES as usize)
            .map(|i| {
                let view = match self.probes.cubes.get(i) {
                    Some(c) if with_probes => c.cube_view,
                    _ => res.black_cube.1,
                };
                image(view, res.clamp_sampler.raw)
            })
            .collect();
        let w = |binding: u32, ty: vk::DescriptorType| {
            vk::WriteDescriptorSet::default()
                .dst_set(set)
                .dst_binding(binding)
                .descriptor_type(ty)
        };
        let writes = [
            w(BINDING_FRAME, vk::DescriptorType::UNIFORM_BUFFER).buffer_info(&frame),
            w(BINDING_PASSES, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&passes),
            w(BINDING_DRAWS, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&draws),
            w(BINDING_TEXTURES, vk::DescriptorType::COMBINED_IMAGE_SAMPLER).image_info(&textures),
            w(BINDING_ENV_CUBE, vk::DescriptorType::COMBINED_IMAGE_SAMPLER).image_info(&env_cube),
            w(BINDING_ENV_EQUIRECT, vk::DescriptorType::COMBINED_IMAGE_SAMPLER).image_info(&env_equirect),
            w(BINDING_PROBES, vk::DescriptorType::COMBINED_IMAGE_SAMPLER).image_info(&probes),
        ];
        unsafe { self.device.raw.update_descriptor_sets(&writes, &[]) };
    }

    pub fn plan(&self) -> &FramePlan {
        &self.plan
    }

    /// Renders one frame of `scene` (the scene this renderer was made for).
    pub fn render(&mut self, scene: &Scene) -> Result<Frame> {
        let data = FrameData::build(scene, &self.plan);
        debug_assert_eq!(data.passes.len(), 1 + self.plan.face_count());
        self.frame_buffer.write(0, bytemuck::bytes_of(&data.frame));
        self.pass_buffer.write(0, bytemuck::cast_slice(&data.passes));
        self.draw_buffer.write(0, bytemuck::cast_slice(&data.draws));
        let probe_inputs = ViewInputs {
            pipelines: &self.probe_pipelines,
            layout: &self.layout,
            set: self.probe_set,
            resources: &self.resources,
        };
        let main_inputs = ViewInputs {
            pipelines: &self.main_pipelines,
            layout: &self.layout,
            set: self.main_set,
            resources: &self.resources,
        };
        let device = &self.device;
        device.submit_and_wait("frame", |cmd| {
            // Host writes to the per-frame buffers are visible to this submission
            // (vkQueueSubmit is a host-to-device memory dependency).
            self.probes.record(device, cmd, &data, &probe_inputs);
            self.main.record(device, cmd, &data, &main_inputs);
            Ok(())
        })?;
        Ok(Frame {
            width: self.main.width,
            height: self.main.height,
            rgba: self.main.pixels(),
            faces_rendered: self.plan.face_count(),
        })
    }

    /// The faces of probe `index` (in plan order) as last rendered: six RGBA f32
    /// images of `cube_size` squared, +X, -X, +Y, -Y, +Z, -Z.
    pub fn read_probe(&self, index: usize) -> Result<Vec<Vec<f32>>> {
        self.probes.read_back(&self.device, index)
    }

    pub fn probe_size(&self) -> u32 {
        self.probes.size
    }
}
