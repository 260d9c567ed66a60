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
use crate::output::LinearImage;
use crate::reference::bvh::Bvh;
use crate::scene::{Lookup, Scene, Strategy};
use crate::vk::pipeline::PipelineLayout;
use crate::vk::timing::Timestamps;
use crate::vk::{Buffer, Device};
use ash::vk;
use bindings::*;
use gpu::{first_face_pass, FrameData};
use main_pass::MainTarget;
use pass::{Fragments, ViewInputs, ViewPipelines, PUSH_CONSTANT_BYTES};
use plan::{FramePlan, Round};
use probe::ProbeTargets;
use resources::SceneResources;
use std::sync::Arc;

/// A rendered frame: linear RGBA f32 at the supersampled size, rows top to bottom.
#[derive(Debug, Clone)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<f32>,
    /// The supersampling factor the frame was rendered at.
    pub ssaa: u32,
    /// Probe faces rendered for this frame.
    pub faces_rendered: usize,
    pub rounds: RoundsReport,
    pub timing: FrameTiming,
}

impl Frame {
    /// The picture at the output size: each ssaa x ssaa block box-filtered.
    pub fn image(&self) -> LinearImage {
        LinearImage::downsample(self.width, self.height, &self.rgba, self.ssaa)
    }
}

/// What a frame cost.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameTiming {
    /// GPU time of the whole frame (timestamps), when the device has them and
    /// the frame was one submission (not with `converge`).
    pub gpu_ms: Option<f64>,
    /// GPU time of each bounce round (all its probe faces).
    pub round_gpu_ms: Vec<f64>,
    /// GPU time of the main pass.
    pub main_gpu_ms: Option<f64>,
    /// CPU time to plan the frame and record its commands.
    pub cpu_ms: f64,
}

/// How many bounce rounds ran and why they stopped there.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundsReport {
    pub run: usize,
    pub planned: usize,
    /// With `converge`: the largest texel change of each round from the second on.
    pub changes: Vec<f32>,
    pub reason: String,
}

pub struct Renderer {
    device: Arc<Device>,
    /// The plan's shape (probes, rounds, slots) fixed at creation; each frame
    /// re-plans for the scene's current pose and must keep this shape.
    plan: FramePlan,
    probes: ProbeTargets,
    main: MainTarget,
    // Field order is drop order; every Vulkan object below is destroyed before
    // the Arc<Device> it holds is released.
    _descriptor_pool: DescriptorPool,
    /// `state_sets[k]` binds each probe's cube as it is after k rounds (k = 0:
    /// placeholders). Round k reads state k - 1, the main pass the last state.
    /// A probe being written is never bound: its other slot is.
    state_sets: Vec<vk::DescriptorSet>,
    frame_buffer: Buffer,
    pass_buffer: Buffer,
    draw_buffer: Buffer,
    main_pipelines: ViewPipelines,
    probe_pipelines: ViewPipelines,
    layout: PipelineLayout,
    _fragments: (Fragments, Option<Fragments>),
    resources: SceneResources,
    /// Lookup "trace": the BVH's nodes and triangles, rebuilt every frame.
    bvh: Option<[Buffer; 2]>,
    /// The time the BVH was built for (None: a still scene, built once).
    bvh_pose: Option<f64>,
    /// One stamp before the frame, one after each round, one after the main pass.
    timestamps: Option<Timestamps>,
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
fn check_limits(device: &Device, scene: &Scene, plan: &FramePlan, strategy: Strategy) -> Result<()> {
    let info = &device.info;
    let r = &scene.render;
    let file = scene.path.display();
    // The cube size only matters when a probe is rendered.
    if !plan.probes.is_empty()
        && (r.cube_size > info.max_image_dimension_cube
            || r.cube_size > info.max_framebuffer_width.min(info.max_framebuffer_height))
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
    let samplers = MAX_TEXTURES + MAX_PROBES + 2;
    if info.max_per_stage_descriptor_samplers < samplers {
        return Err(Error::NoDevice(format!(
            "{} allows {} samplers per shader stage; cubeflect needs {samplers}",
            info.name, info.max_per_stage_descriptor_samplers
        )));
    }
    if scene.lights.len() > MAX_LIGHTS as usize {
        return Err(Error::BadInput(format!(
            "{file}: the scene has {} lights; at most {MAX_LIGHTS} are supported",
            scene.lights.len()
        )));
    }
    if let Some(why) = info.strategy_unsupported(strategy).filter(|_| !plan.rounds.is_empty()) {
        return Err(Error::BadInput(format!("strategy \"{}\": {why}", strategy.name())));
    }
    // Memory the render targets need, against the largest device-local heap:
    // half of it, to leave room for everything else the device holds.
    let cube = r.cube_size as u64 * r.cube_size as u64;
    let depth_layers = probe::depth_layers(strategy) as u64;
    let probes = plan.probes.len() as u64 * slot_count(plan) as u64 * cube * 6 * 8
        + if plan.probes.is_empty() {
            0
        } else {
            cube * 4 * depth_layers
        };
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

/// The strategy asked for; a defaulted one that this device cannot do falls
/// back to one it can (a chosen one is refused with the reason by check_limits).
fn choose_strategy(info: &crate::vk::DeviceInfo, render: &crate::scene::RenderSettings) -> Strategy {
    let asked = render.strategy;
    match info.strategy_unsupported(asked) {
        Some(why) if !render.origin.strategy_chosen => {
            let other = [Strategy::Layered, Strategy::PerFace]
                .into_iter()
                .find(|s| info.strategy_unsupported(*s).is_none())
                .unwrap_or(Strategy::PerFace);
            log::warn!(
                "the default strategy {} is unavailable, using {}: {why}",
                asked.name(),
                other.name()
            );
            other
        }
        _ => asked,
    }
}

/// Set 0 as every scene shader sees it (numbers from bindings.rs).
pub fn scene_bindings(stages: vk::ShaderStageFlags) -> Vec<vk::DescriptorSetLayoutBinding<'static>> {
    let binding = |b: u32, ty: vk::DescriptorType, count: u32| {
        vk::DescriptorSetLayoutBinding::default()
            .binding(b)
            .descriptor_type(ty)
            .descriptor_count(count)
            .stage_flags(stages)
    };
    let sampler = vk::DescriptorType::COMBINED_IMAGE_SAMPLER;
    vec![
        binding(BINDING_FRAME, vk::DescriptorType::UNIFORM_BUFFER, 1),
        binding(BINDING_PASSES, vk::DescriptorType::STORAGE_BUFFER, 1),
        binding(BINDING_DRAWS, vk::DescriptorType::STORAGE_BUFFER, 1),
        binding(BINDING_TEXTURES, sampler, MAX_TEXTURES),
        binding(BINDING_ENV_CUBE, sampler, 1),
        binding(BINDING_ENV_EQUIRECT, sampler, 1),
        binding(BINDING_PROBES, sampler, MAX_PROBES),
    ]
}

/// The BVH's storage buffers (lookup "trace" and the reference).
pub fn bvh_bindings(stages: vk::ShaderStageFlags) -> [vk::DescriptorSetLayoutBinding<'static>; 2] {
    [BINDING_BVH_NODES, BINDING_TRIANGLES].map(|b| {
        vk::DescriptorSetLayoutBinding::default()
            .binding(b)
            .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(1)
            .stage_flags(stages)
    })
}

pub fn write_bvh(device: &Device, set: vk::DescriptorSet, nodes: &Buffer, tris: &Buffer) {
    let info = |b: &Buffer| {
        [vk::DescriptorBufferInfo {
            buffer: b.raw,
            offset: 0,
            range: vk::WHOLE_SIZE,
        }]
    };
    let (n, t) = (info(nodes), info(tris));
    let w = |binding: u32| {
        vk::WriteDescriptorSet::default()
            .dst_set(set)
            .dst_binding(binding)
            .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
    };
    let writes = [
        w(BINDING_BVH_NODES).buffer_info(&n),
        w(BINDING_TRIANGLES).buffer_info(&t),
    ];
    unsafe { device.raw.update_descriptor_sets(&writes, &[]) };
}

/// Fills the scene bindings of `set`: the frame, pass and draw buffers (in that
/// order), the scene's textures and environment, and `probes` in the probe slots.
pub fn write_scene_set(
    device: &Device,
    set: vk::DescriptorSet,
    res: &SceneResources,
    [frame, passes, draws]: [&Buffer; 3],
    probes: &[vk::ImageView],
) {
    let image = |view: vk::ImageView, sampler: vk::Sampler| vk::DescriptorImageInfo {
        sampler,
        image_view: view,
        image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
    };
    let buf = |b: &Buffer| {
        [vk::DescriptorBufferInfo {
            buffer: b.raw,
            offset: 0,
            range: vk::WHOLE_SIZE,
        }]
    };
    let (frame, passes, draws) = (buf(frame), buf(passes), buf(draws));
    let textures: Vec<_> = (0..MAX_TEXTURES as usize)
        .map(|i| image(res.textures.get(i).map_or(res.white.1, |t| t.1), res.repeat_sampler.raw))
        .collect();
    let env_cube = [image(res.env_cube.1, res.clamp_sampler.raw)];
    let env_equirect = [image(res.env_equirect.1, res.equirect_sampler.raw)];
    let probes: Vec<_> = probes.iter().map(|v| image(*v, res.clamp_sampler.raw)).collect();
    let w = |binding: u32, ty: vk::DescriptorType| {
        vk::WriteDescriptorSet::default()
            .dst_set(set)
            .dst_binding(binding)
            .descriptor_type(ty)
    };
    let sampler = vk::DescriptorType::COMBINED_IMAGE_SAMPLER;
    let writes = [
        w(BINDING_FRAME, vk::DescriptorType::UNIFORM_BUFFER).buffer_info(&frame),
        w(BINDING_PASSES, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&passes),
        w(BINDING_DRAWS, vk::DescriptorType::STORAGE_BUFFER).buffer_info(&draws),
        w(BINDING_TEXTURES, sampler).image_info(&textures),
        w(BINDING_ENV_CUBE, sampler).image_info(&env_cube),
        w(BINDING_ENV_EQUIRECT, sampler).image_info(&env_equirect),
        w(BINDING_PROBES, sampler).image_info(&probes),
    ];
    unsafe { device.raw.update_descriptor_sets(&writes, &[]) };
}

/// Cube images each probe needs: two once any round writes the second slot.
fn slot_count(plan: &FramePlan) -> usize {
    if plan.renders().any(|(_, r)| r.write_slot == 1) {
        2
    } else {
        1
    }
}

/// The plan's shape: what the GPU objects were made for.
fn shape(plan: &FramePlan) -> Vec<(usize, usize, usize)> {
    plan.renders()
        .map(|(r, p)| (r.number as usize, p.probe, p.write_slot))
        .collect()
}

impl Renderer {
    /// Uploads the scene and creates every target and pipeline its frames need.
    pub fn new(device: &Arc<Device>, scene: &Scene) -> Result<Renderer> {
        let plan = FramePlan::new(scene);
        let strategy = choose_strategy(&device.info, &scene.render);
        check_limits(device, scene, &plan, strategy)?;
        let resources = SceneResources::new(device, scene)?;
        let names: Vec<String> = plan
            .probes
            .iter()
            .map(|p| scene.objects[p.reflector].name.clone())
            .collect();
        let probes = ProbeTargets::new(device, strategy, scene.render.cube_size, &names, slot_count(&plan))?;
        let main = MainTarget::new(
            device,
            scene.render.width * scene.render.ssaa,
            scene.render.height * scene.render.ssaa,
        )?;

        let tracing = scene.render.lookup == Lookup::Trace;
        let mut bindings = scene_bindings(vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT);
        if tracing {
            bindings.extend(bvh_bindings(vk::ShaderStageFlags::FRAGMENT));
        }
        let layout = PipelineLayout::new(device, "scene layout", &bindings, PUSH_CONSTANT_BYTES)?;
        let fragments = Fragments::new(device, false)?;
        let main_fragments = if tracing {
            Some(Fragments::new(device, true)?)
        } else {
            None
        };
        let main_pipelines = ViewPipelines::new(
            device,
            "main",
            "",
            main_fragments.as_ref().unwrap_or(&fragments),
            &layout,
            &main.render_pass,
            vk::FrontFace::COUNTER_CLOCKWISE,
        )?;
        let variant = match strategy {
            Strategy::PerFace => "",
            Strategy::Multiview => "_multiview",
            Strategy::Layered => "_layered",
        };
        let probe_pipelines = ViewPipelines::new(
            device,
            &format!("probe {}", strategy.name()),
            variant,
            &fragments,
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
        let bvh = if tracing {
            let b = Bvh::build(scene, scene.camera.eye);
            Some([
                Buffer::with_data(device, "bvh nodes", bytemuck::cast_slice(&b.nodes), storage)?,
                Buffer::with_data(device, "bvh triangles", bytemuck::cast_slice(&b.triangles), storage)?,
            ])
        } else {
            None
        };

        let plan_rounds = plan.rounds.len();
        let sets = plan_rounds as u32 + 1;
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::UNIFORM_BUFFER,
                descriptor_count: sets,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_BUFFER,
                descriptor_count: 4 * sets,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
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
        let set_layouts = vec![layout.set_layout; sets as usize];
        let state_sets = unsafe {
            device.raw.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(raw_pool)
                    .set_layouts(&set_layouts),
            )
        }?;
        for (k, set) in state_sets.iter().enumerate() {
            device.set_name(*set, &format!("probes after round {k}"));
        }

        let renderer = Renderer {
            device: device.clone(),
            plan,
            probes,
            main,
            _descriptor_pool: descriptor_pool,
            state_sets,
            frame_buffer,
            pass_buffer,
            draw_buffer,
            main_pipelines,
            probe_pipelines,
            layout,
            _fragments: (fragments, main_fragments),
            resources,
            bvh,
            bvh_pose: Some(scene.time).filter(|_| scene.is_animated()),
            timestamps: Timestamps::new(device, plan_rounds as u32 + 2)?,
        };
        for (k, set) in renderer.state_sets.iter().enumerate() {
            renderer.write_set(*set, &renderer.plan.slots_after(k));
        }
        Ok(renderer)
    }

    /// Fills a descriptor set; `slots[p]` picks which cube of probe p is bound.
    fn write_set(&self, set: vk::DescriptorSet, slots: &[Option<usize>]) {
        let probes: Vec<vk::ImageView> = (0..MAX_PROBES as usize)
            .map(|p| match (self.probes.cubes.get(p), slots.get(p).copied().flatten()) {
                (Some(cube), Some(slot)) => cube.slots[slot].cube_view,
                _ => self.resources.black_cube.1,
            })
            .collect();
        write_scene_set(
            &self.device,
            set,
            &self.resources,
            [&self.frame_buffer, &self.pass_buffer, &self.draw_buffer],
            &probes,
        );
        if let Some([nodes, tris]) = &self.bvh {
            write_bvh(&self.device, set, nodes, tris);
        }
    }

    pub fn plan(&self) -> &FramePlan {
        &self.plan
    }

    /// Renders one frame of `scene` as posed now (the scene this renderer was
    /// made for, at any time): probes follow their reflectors, each round reads
    /// the previous one, and the main pass reads the last round that ran.
    pub fn render(&mut self, scene: &Scene) -> Result<Frame> {
        let cpu_start = std::time::Instant::now();
        let mut cpu_ms = 0.0;
        let plan = FramePlan::new(scene);
        if shape(&plan) != shape(&self.plan) || plan.probes.len() != self.plan.probes.len() {
            return Err(Error::BadInput(format!(
                "{}: the scene's mirrors or bounces changed since the renderer was made",
                scene.path.display()
            )));
        }
        let data = FrameData::build(scene, &plan);
        let posed = Some(scene.time).filter(|_| scene.is_animated());
        if let (Some([nodes, tris]), true) = (&mut self.bvh, posed != self.bvh_pose) {
            // Objects and the eye moved: the camera-relative BVH is rebuilt (a
            // still scene keeps the one built with the renderer). Its shape
            // depends on the triangle count alone, so the sizes hold.
            let b = Bvh::build(scene, scene.camera.eye);
            self.bvh_pose = posed;
            nodes.write(0, bytemuck::cast_slice(&b.nodes));
            tris.write(0, bytemuck::cast_slice(&b.triangles));
        }
        self.frame_buffer.write(0, bytemuck::bytes_of(&data.frame));
        self.pass_buffer.write(0, bytemuck::cast_slice(&data.passes));
        self.draw_buffer.write(0, bytemuck::cast_slice(&data.draws));
        // Host writes to these buffers are visible to the submissions below
        // (vkQueueSubmit is a host-to-device memory dependency).
        let planned = plan.rounds.len();
        let (run, changes) = match scene.render.converge {
            None => {
                self.device.submit_and_wait("frame", |cmd| {
                    let ts = self.timestamps.as_ref();
                    if let Some(t) = ts {
                        t.reset(cmd);
                        t.stamp(cmd, 0);
                    }
                    for k in 0..planned {
                        self.record_round(cmd, &plan, &data, k);
                        if let Some(t) = ts {
                            t.stamp(cmd, k as u32 + 1);
                        }
                    }
                    self.record_main(cmd, &data, planned);
                    if let Some(t) = ts {
                        t.stamp(cmd, planned as u32 + 1);
                    }
                    cpu_ms = cpu_start.elapsed().as_secs_f64() * 1e3;
                    Ok(())
                })?;
                (planned, Vec::new())
            }
            Some(eps) => {
                let mut changes = Vec::new();
                let mut run = 0;
                while run < planned {
                    self.device.submit_and_wait("bounce round", |cmd| {
                        self.record_round(cmd, &plan, &data, run);
                        Ok(())
                    })?;
                    run += 1;
                    if run >= 2 {
                        let change = self.round_change(&plan.rounds[run - 1])?;
                        changes.push(change);
                        if change <= eps as f32 {
                            break;
                        }
                    }
                }
                self.device.submit_and_wait("main pass", |cmd| {
                    self.record_main(cmd, &data, run);
                    Ok(())
                })?;
                (run, changes)
            }
        };
        let reason = match (scene.render.converge, changes.last()) {
            (Some(eps), Some(&c)) if run < planned || c <= eps as f32 => {
                format!(
                    "converged after {run} round(s): the last changed no probe texel by more than {c:.3e} <= {eps:e}"
                )
            }
            _ => plan.describe(),
        };
        let faces_rendered = plan.rounds[..run].iter().map(|r| r.renders.len() * 6).sum();
        let mut timing = FrameTiming {
            cpu_ms,
            ..Default::default()
        };
        if let (None, Some(t)) = (scene.render.converge, &self.timestamps) {
            let ns = t.read(planned as u32 + 2)?;
            let ms: Vec<f64> = ns.windows(2).map(|w| (w[1] - w[0]) / 1e6).collect();
            timing.gpu_ms = ns.last().map(|n| n / 1e6);
            timing.main_gpu_ms = ms.last().copied();
            timing.round_gpu_ms = ms[..ms.len() - 1].to_vec();
        }
        Ok(Frame {
            width: self.main.width,
            height: self.main.height,
            rgba: self.main.pixels(),
            ssaa: scene.render.ssaa,
            faces_rendered,
            rounds: RoundsReport {
                run,
                planned,
                changes,
                reason,
            },
            timing,
        })
    }

    /// Records round `k` (0-based) of the plan: every probe render it holds,
    /// reading the probes as round k - 1 left them.
    fn record_round(&self, cmd: vk::CommandBuffer, plan: &FramePlan, data: &FrameData, k: usize) {
        let inputs = ViewInputs {
            pipelines: &self.probe_pipelines,
            layout: &self.layout,
            set: self.state_sets[k],
            resources: &self.resources,
        };
        let first_render: usize = plan.rounds[..k].iter().map(|r| r.renders.len()).sum();
        self.device.begin_label(cmd, &format!("bounce round {}", k + 1));
        for (j, render) in plan.rounds[k].renders.iter().enumerate() {
            let index = first_render + j;
            self.probes.record(
                &self.device,
                cmd,
                render,
                first_face_pass(index),
                &data.render_calls[index],
                &inputs,
            );
        }
        self.device.end_label(cmd);
    }

    fn record_main(&self, cmd: vk::CommandBuffer, data: &FrameData, rounds_done: usize) {
        let inputs = ViewInputs {
            pipelines: &self.main_pipelines,
            layout: &self.layout,
            set: self.state_sets[rounds_done],
            resources: &self.resources,
        };
        self.main.record(&self.device, cmd, data, &inputs);
    }

    /// The largest change of any texel channel between what `round` wrote and
    /// what the round before left, over the probes it rendered. Read back to the
    /// CPU: `--converge` is a measurement, not a fast path.
    fn round_change(&self, round: &Round) -> Result<f32> {
        let mut worst = 0.0f32;
        for r in &round.renders {
            let Some(before) = round.read_slots[r.probe] else {
                continue;
            };
            let a = self.probes.read_back(&self.device, r.probe, before)?;
            let b = self.probes.read_back(&self.device, r.probe, r.write_slot)?;
            for (fa, fb) in a.iter().zip(&b) {
                for (x, y) in fa.iter().zip(fb) {
                    let d = (x - y).abs();
                    // NaN never compares greater: count it as an infinite change.
                    worst = if d.is_nan() { f32::INFINITY } else { worst.max(d) };
                }
            }
        }
        Ok(worst)
    }

    /// The faces of probe `index` (in plan order) as the main pass last saw them:
    /// six RGBA f32 images of `cube_size` squared, +X, -X, +Y, -Y, +Z, -Z.
    pub fn read_probe(&self, index: usize) -> Result<Vec<Vec<f32>>> {
        let slot = self.plan.main_read_slots.get(index).copied().flatten().unwrap_or(0);
        self.probes.read_back(&self.device, index, slot)
    }

    pub fn probe_size(&self) -> u32 {
        self.probes.size
    }
}
