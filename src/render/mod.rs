//! The rasterizer: the dynamic cubemap technique. Plans a frame, fills the
//! GPU's per-frame data, records the probe faces and the main pass, and reads
//! the picture back, with up to `FRAMES_IN_FLIGHT` frames on the GPU at once.

mod distance;
pub mod faces;
pub mod frame_data;
pub mod layout;
pub mod limits;
pub mod main_pass;
pub mod pass;
pub mod plan;
pub mod planar;
pub mod prefilter;
pub mod probe;
mod sets;
pub mod sizing;
pub mod timing;

use crate::error::{Error, Result};
use crate::gpu_scene::bvh::{Bvh, BvhBuffers};
use crate::gpu_scene::mesh::GpuMeshes;
use crate::gpu_scene::view::GpuView;
use crate::gpu_scene::{scene_set_bindings, write_scene_set, GpuScene, SceneSetInputs};
use crate::output::LinearImage;
use crate::scene::{Lookup, Scene, Strategy};
use crate::vk::pipeline::PipelineLayout;
use crate::vk::timing::Timestamps;
use crate::vk::{Buffer, Cmd, DescriptorPool, DescriptorSetLayout, Device, Serial};
use ash::vk;
use frame_data::{first_face_view, FrameData, GpuDraw};
use main_pass::MainTarget;
use pass::{Fragments, ViewInputs, ViewKind, ViewPipelines, PUSH_CONSTANT_BYTES};
use plan::{FramePlan, PlanOptions, ProbeHistory, Round, Work};
use planar::PlanarTargets;
use prefilter::Prefilter;
use probe::ProbeTargets;
use std::collections::HashMap;
use std::sync::Arc;
use timing::{pass_timings, PassKind, PassStamps, PassTiming, Stamper};

/// Frames that may be on the GPU at once: frame N + 1 is planned and recorded
/// while frame N renders. Each has its own buffers, descriptor sets, read-back
/// buffer and timestamps; the probes and render targets are shared (the render
/// passes' dependencies order one frame's use before the next one's).
pub const FRAMES_IN_FLIGHT: usize = 2;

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
    /// What the frame rendered and what it skipped.
    pub work: Work,
    /// How the main pass shaded its mirror pixels (supersampled pixels).
    pub lookups: LookupCounts,
    pub rounds: RoundsReport,
    pub timing: FrameTiming,
}

impl Frame {
    /// The picture at the output size: each ssaa x ssaa block box-filtered.
    pub fn image(&self) -> LinearImage {
        LinearImage::downsample(self.width, self.height, &self.rgba, self.ssaa)
    }
}

/// Mirror pixels of the main pass (at the supersampled size) by how they
/// were shaded: from a probe, or by tracing the ray (lookup "trace", and
/// "hybrid" where the probe cannot answer).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LookupCounts {
    pub mirror_pixels: usize,
    pub traced_pixels: usize,
}

impl LookupCounts {
    /// Counts the flags the mesh shader leaves in the main pass's alpha.
    pub fn of(rgba: &[f32]) -> LookupCounts {
        let mut c = LookupCounts::default();
        for p in rgba.chunks_exact(4) {
            // 1: looked up, 2: traced (glsl/include/mesh_fragment.glsl).
            if p[3] == 1.0 || p[3] == 2.0 {
                c.mirror_pixels += 1;
            }
            if p[3] == 2.0 {
                c.traced_pixels += 1;
            }
        }
        c
    }

    /// The share of mirror pixels traced (None: no mirror pixel).
    pub fn traced_fraction(&self) -> Option<f64> {
        (self.mirror_pixels > 0).then(|| self.traced_pixels as f64 / self.mirror_pixels as f64)
    }
}

/// What a frame cost.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameTiming {
    /// GPU time of the whole frame (timestamps), when the device has them
    /// (with `converge`, the sum of its rounds and its main pass).
    pub gpu_ms: Option<f64>,
    /// GPU time of each bounce round (all its probe faces).
    pub round_gpu_ms: Vec<f64>,
    /// GPU time of the main pass (its sky included).
    pub main_gpu_ms: Option<f64>,
    /// Every timed pass in recording order: probe faces (or probe passes),
    /// rounds and the main pass (one figure, its sky included).
    pub passes: Vec<PassTiming>,
    /// CPU time to plan the frame and record its commands.
    pub cpu_ms: f64,
    /// Of `cpu_ms`, the time to plan and fill the frame's data.
    pub plan_ms: f64,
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

/// A frame submitted and not yet finished.
struct Pending {
    serial: Serial,
    ssaa: u32,
    work: Work,
    rounds: RoundsReport,
    cpu_ms: f64,
    plan_ms: f64,
    /// The timed passes and how many stamps were written (0: not timed).
    passes: Vec<PassStamps>,
    stamps: u32,
    /// The frame was several submissions (`converge`): its GPU time is the
    /// sum of its rounds and main pass, not the span from first to last stamp.
    gpu_sums_passes: bool,
}

/// What one frame in flight owns.
struct FrameSlot {
    frame_uniforms: Buffer,
    views: Buffer,
    draws: Buffer,
    /// Lookup "trace": the BVH's nodes and triangles.
    bvh: Option<BvhBuffers>,
    /// The scene time the BVH was built for (None: a still scene, built once).
    bvh_time: Option<f64>,
    scene_set: vk::DescriptorSet,
    /// `probe_sets[s]` binds the draws and every probe's cube in slot s; the
    /// last binds the placeholder (passes that sample no probe). A round binds
    /// the slot it reads, never the one it writes.
    probe_sets: Vec<vk::DescriptorSet>,
    readback: Buffer,
    /// One stamp before the frame, one after each round, one after the main pass.
    timestamps: Option<Timestamps>,
    pending: Option<Pending>,
}

impl FrameSlot {
    /// Frame slot `i`'s buffers, made for `data`'s sizes, with its sets.
    fn new(
        device: &Arc<Device>,
        i: usize,
        scene: &Scene,
        data: &FrameData,
        (scene_set, probe_sets): (vk::DescriptorSet, Vec<vk::DescriptorSet>),
        main: &MainTarget,
        stamps: u32,
    ) -> Result<FrameSlot> {
        let name = |what: &str| format!("frame {i} {what}");
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let bvh = if scene.render.lookup.traces() {
            Some(BvhBuffers::new(
                device,
                &name("bvh"),
                &Bvh::build(scene, scene.camera.eye),
            )?)
        } else {
            None
        };
        device.set_name(scene_set, &name("scene set"));
        for (s, set) in probe_sets.iter().enumerate() {
            device.set_name(*set, &name(&format!("draws, probes of slot {s}")));
        }
        if let Some(last) = probe_sets.last() {
            device.set_name(*last, &name("draws, no probes"));
        }
        Ok(FrameSlot {
            frame_uniforms: buffer_for(
                device,
                &name("uniforms"),
                &[data.frame],
                vk::BufferUsageFlags::UNIFORM_BUFFER,
            )?,
            views: buffer_for::<GpuView>(device, &name("views"), &data.views, storage)?,
            draws: buffer_for::<GpuDraw>(device, &name("draws"), &data.draws, storage)?,
            bvh,
            bvh_time: Some(scene.time).filter(|_| scene.is_animated()),
            scene_set,
            timestamps: Timestamps::new(device, &name("timestamps"), stamps)?,
            probe_sets,
            readback: main.readback(device, &name("read-back"))?,
            pending: None,
        })
    }

    /// Points set 0 at this slot's buffers and each set 1 at its draws and at
    /// the probes of its slot.
    fn write_sets(
        &self,
        device: &Device,
        gpu: &GpuScene,
        targets: (&ProbeTargets, &PlanarTargets),
        rough: (Option<&Prefilter>, &Buffer),
    ) {
        let inputs = SceneSetInputs {
            frame_uniforms: &self.frame_uniforms,
            views: &self.views,
            bvh: self.bvh.as_ref(),
        };
        write_scene_set(device, self.scene_set, gpu, &inputs);
        let last = self.probe_sets.len() - 1;
        for (slot, set) in self.probe_sets.iter().enumerate() {
            let read = (slot < last).then_some(slot);
            sets::write_raster_set(device, *set, &self.draws, targets, rough, read);
        }
    }
}

/// The GPU objects every frame records with.
struct Passes {
    layout: PipelineLayout,
    main: ViewPipelines,
    probe: ViewPipelines,
    /// Multiview: the probe pipelines of each narrowed view mask, made with it.
    narrowed: HashMap<u8, ViewPipelines>,
    /// Planar probes (one view), when the scene has one: mirrored once
    /// (clockwise is front), and mirrored twice (counter-clockwise again).
    planar: Option<[ViewPipelines; 2]>,
    fragments: (Fragments, Option<Fragments>),
}

pub struct Renderer {
    device: Arc<Device>,
    /// The plan's shape (probes, rounds, slots) fixed at creation; each frame
    /// re-plans for the scene's current pose and must keep this shape.
    plan: FramePlan,
    /// Kept alive for the descriptor sets that point at it.
    _gpu: GpuScene,
    meshes: GpuMeshes,
    probes: ProbeTargets,
    planar: PlanarTargets,
    /// Rough mirrors' prefiltered probes (None: no rough mirror with a probe).
    prefilter: Option<Prefilter>,
    /// The split-sum DFG table (a placeholder without rough mirrors).
    _dfg: Buffer,
    /// Per object: a rough mirror (its probe is prefiltered when rendered).
    rough: Vec<bool>,
    /// Per probe, its reflector's name (profile labels).
    names: Vec<String>,
    main: MainTarget,
    passes: Passes,
    _set_layouts: [DescriptorSetLayout; 2],
    _pool: DescriptorPool,
    slots: Vec<FrameSlot>,
    /// What the probe images hold from the frames submitted so far.
    history: Option<ProbeHistory>,
    /// The slot the last submitted frame's main pass sampled.
    main_read_slot: Option<usize>,
    /// Per probe, the mip level the last submitted frame renders and samples it at.
    probe_levels: Vec<u32>,
    /// Frames submitted and frames finished so far; frame i uses slot i % N.
    submitted: u64,
    finished: u64,
}

fn buffer_for<T: bytemuck::Pod>(
    device: &Arc<Device>,
    name: &str,
    items: &[T],
    usage: vk::BufferUsageFlags,
) -> Result<Buffer> {
    Buffer::with_data(device, name, bytemuck::cast_slice(items), usage)
}

/// Writes `items` into a buffer made for this plan's shape.
fn rewrite<T: bytemuck::Pod>(buffer: &mut Buffer, items: &[T]) -> Result<()> {
    let bytes: &[u8] = bytemuck::cast_slice(items);
    if bytes.len() as u64 > buffer.size {
        return Err(Error::BadInput(
            "the frame needs more views or draws than the renderer was made for".into(),
        ));
    }
    buffer.write(0, bytes);
    Ok(())
}

impl Passes {
    fn new(
        device: &Arc<Device>,
        strategy: Strategy,
        tracing: bool,
        set_layouts: &[DescriptorSetLayout; 2],
        (probes, planar): (&ProbeTargets, &PlanarTargets),
        main: &MainTarget,
    ) -> Result<Passes> {
        let layout = PipelineLayout::new(
            device,
            "raster layout",
            &[&set_layouts[0], &set_layouts[1]],
            PUSH_CONSTANT_BYTES,
        )?;
        let fragments = Fragments::new(device, false)?;
        let main_fragments = if tracing {
            Some(Fragments::new(device, true)?)
        } else {
            None
        };
        let main_kind = ViewKind {
            name: "main",
            variant: "",
            front_face: vk::FrontFace::COUNTER_CLOCKWISE,
        };
        let main_pipelines = ViewPipelines::new(
            device,
            &main_kind,
            main_fragments.as_ref().unwrap_or(&fragments),
            &layout,
            &main.render_pass,
        )?;
        let probe_kind = ViewKind {
            name: &format!("probe {}", strategy.name()),
            variant: match strategy {
                Strategy::PerFace => "",
                Strategy::Multiview => "_multiview",
                Strategy::Layered => "_layered",
            },
            front_face: vk::FrontFace::CLOCKWISE,
        };
        let probe_pipelines = ViewPipelines::new(device, &probe_kind, &fragments, &layout, &probes.render_pass)?;
        let planar = if planar.count > 0 {
            let pipelines = |name: &str, front_face| {
                let kind = ViewKind {
                    name,
                    variant: "",
                    front_face,
                };
                ViewPipelines::new(device, &kind, &fragments, &layout, &planar.render_pass)
            };
            Some([
                pipelines("planar probe", vk::FrontFace::CLOCKWISE)?,
                pipelines("planar probe (mirrored twice)", vk::FrontFace::COUNTER_CLOCKWISE)?,
            ])
        } else {
            None
        };
        Ok(Passes {
            layout,
            main: main_pipelines,
            probe: probe_pipelines,
            narrowed: HashMap::new(),
            planar,
            fragments: (fragments, main_fragments),
        })
    }
}

/// Refuses what rough mirrors cannot do yet: only cube probes of a fixed
/// size are prefiltered, and lookup "trace" traces perfect mirrors.
fn check_rough(scene: &Scene) -> Result<()> {
    for o in scene.objects.iter().filter(|o| o.material.roughness > 0.0) {
        check_rough_mirror(scene, o)?;
    }
    Ok(())
}

fn check_rough_mirror(scene: &Scene, o: &crate::scene::Object) -> Result<()> {
    let why = if scene.render.bounces == 0 {
        "bounces = 0 (environment mapping) has no probe to prefilter yet; use 1 or more"
    } else if !scene.render.cube_auto && prefilter::levels_for(scene.render.cube_size) < 2 {
        "cube_size below 16 leaves no roughness band to prefilter; use 16 or more"
    } else if scene.render.cube_auto {
        "cube_size = \"auto\" is not prefiltered yet; give the probes a size"
    } else if scene.render.lookup == Lookup::Trace {
        "lookup \"trace\" traces perfect mirrors only; use infinite, box, distance or hybrid (or `cubeflect reference`)"
    } else if o.probe_kind == crate::scene::ProbeKind::Planar {
        "planar probes are not prefiltered; use [object.probe] kind = \"cube\""
    } else {
        return Ok(());
    };
    Err(Error::BadInput(format!(
        "{}: object \"{}\" has roughness {}: {why}",
        scene.path.display(),
        o.name,
        o.material.roughness
    )))
}

/// How a renderer hands its pictures on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    /// Each frame is copied back and checked: `Frame::rgba` holds it.
    ReadBack,
    /// Each frame stays on the GPU for a later pass to sample (the viewer):
    /// `Frame::rgba` is empty and `main_color` names the image.
    Sampled,
}

impl Renderer {
    /// Uploads the scene and creates every target, pipeline and per-frame
    /// resource its frames need; frames are read back.
    pub fn new(device: &Arc<Device>, scene: &Scene) -> Result<Renderer> {
        Self::with_output(device, scene, Output::ReadBack)
    }

    /// As `new`, handing frames on as `output` says.
    pub fn with_output(device: &Arc<Device>, scene: &Scene, output: Output) -> Result<Renderer> {
        check_rough(scene)?;
        // Sized for the most any frame renders: every face of every probe.
        let everything = PlanOptions {
            no_skip: true,
            history: None,
            frame: 0,
        };
        let plan = FramePlan::with_options(scene, &everything);
        let strategy = limits::choose_strategy(&device.info, &scene.render);
        limits::check_limits(&device.info, scene, &plan, strategy, FRAMES_IN_FLIGHT as u32)?;
        let gpu = GpuScene::new(device, scene)?;
        let meshes = GpuMeshes::new(device, scene)?;
        let names: Vec<String> = plan
            .probes
            .iter()
            .map(|p| scene.objects[p.reflector].name.clone())
            .collect();
        let sizes = (scene.render.cube_size, sizing::probe_levels(&scene.render));
        let hybrid = scene.render.lookup == Lookup::Hybrid;
        let mut probes = ProbeTargets::new(device, strategy, sizes, &names, plan.slot_count(), hybrid)?;
        let rough = plan
            .probes
            .iter()
            .any(|p| scene.objects[p.reflector].material.roughness > 0.0);
        let prefilter = match (rough, probes.all_cubes_view()?) {
            (true, Some(view)) => Some(Prefilter::new(
                device,
                (scene.render.cube_size, probes.layout),
                view,
                &probes.sampler,
            )?),
            _ => None,
        };
        let dfg = if rough {
            prefilter::dfg_buffer(device)?
        } else {
            Buffer::with_data(device, "no DFG table", &[0; 16], vk::BufferUsageFlags::STORAGE_BUFFER)?
        };
        let planar_names: Vec<String> = plan
            .probes
            .iter()
            .filter(|p| p.planar.is_some())
            .map(|p| scene.objects[p.reflector].name.clone())
            .collect();
        let planar = PlanarTargets::new(device, plan.planar_extent, &planar_names, plan.slot_count())?;
        let main = MainTarget::new(
            device,
            scene.render.width * scene.render.ssaa,
            scene.render.height * scene.render.ssaa,
            output == Output::Sampled,
        )?;
        let tracing = scene.render.lookup.traces();
        let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        // Set 0 (SET_SCENE) and set 1 (SET_TECHNIQUE), in that order.
        let set_layouts = [
            DescriptorSetLayout::new(device, "scene set", &scene_set_bindings(stages, tracing))?,
            DescriptorSetLayout::new(device, "raster set", &sets::raster_set_bindings())?,
        ];
        let passes = Passes::new(device, strategy, tracing, &set_layouts, (&probes, &planar), &main)?;
        // A set per probe slot and one binding no probe.
        let probe_slots = if plan.probes.is_empty() {
            0
        } else {
            plan.slot_count() as u32
        } + 1;
        let n = FRAMES_IN_FLIGHT as u32;
        let (pool, mut allocated) = DescriptorPool::with_sets(
            device,
            "renderer sets",
            &[(&set_layouts[0], n), (&set_layouts[1], n * probe_slots)],
        )?;
        let (scene_sets, mut probe_sets) = (allocated.remove(0), allocated.remove(0));
        let data = FrameData::build(scene, &plan);
        let mut slots = Vec::with_capacity(FRAMES_IN_FLIGHT);
        for (i, scene_set) in scene_sets.into_iter().enumerate() {
            let sets = (scene_set, probe_sets.drain(..probe_slots as usize).collect());
            // One stamp before the frame, one after each probe face, each
            // round and the main pass, and one to spare; `converge` adds one before
            // each of its submissions; each round may prefilter every probe
            // (rough mirrors), one stamp each.
            let stamps = 1 + plan.planned_rounds as u32 * (2 + 7 * plan.probes.len() as u32) + 3;
            let slot = FrameSlot::new(device, i, scene, &data, sets, &main, stamps)?;
            slot.write_sets(device, &gpu, (&probes, &planar), (prefilter.as_ref(), &dfg));
            slots.push(slot);
        }
        Ok(Renderer {
            device: device.clone(),
            plan,
            _gpu: gpu,
            meshes,
            probes,
            planar,
            prefilter,
            _dfg: dfg,
            rough: scene.objects.iter().map(|o| o.material.roughness > 0.0).collect(),
            names,
            main,
            passes,
            _set_layouts: set_layouts,
            _pool: pool,
            slots,
            history: None,
            main_read_slot: None,
            probe_levels: Vec::new(),
            submitted: 0,
            finished: 0,
        })
    }

    pub fn plan(&self) -> &FramePlan {
        &self.plan
    }

    /// Frames submitted and not yet finished.
    pub fn in_flight(&self) -> usize {
        (self.submitted - self.finished) as usize
    }

    /// Renders one frame of `scene` as posed now and waits for it.
    pub fn render(&mut self, scene: &Scene) -> Result<Frame> {
        if self.in_flight() > 0 {
            return Err(Error::BadInput(
                "render() with frames in flight: finish them first".into(),
            ));
        }
        self.submit(scene)?;
        self.finish()
    }

    /// Renders `scene` at each of `times`, keeping up to `in_flight` frames on
    /// the GPU (1: one at a time), and hands each finished frame to `consume`
    /// in order while the next ones render.
    pub fn render_sequence(
        &mut self,
        scene: &mut Scene,
        times: &[f64],
        in_flight: usize,
        mut consume: impl FnMut(usize, Frame) -> Result<()>,
    ) -> Result<()> {
        self.run_frames(
            times.len(),
            in_flight,
            |r, i| {
                scene.set_time(times[i]);
                r.submit(scene)
            },
            |i, frame, _| consume(i, frame),
        )
    }

    /// The frame loop: `submit(self, i)` submits frame i (posing the scene as
    /// it likes) while at most `in_flight` frames are on the GPU; each finished
    /// frame goes to `consume(i, frame, when its finish began)`, in order.
    pub fn run_frames(
        &mut self,
        count: usize,
        in_flight: usize,
        mut submit: impl FnMut(&mut Renderer, usize) -> Result<()>,
        mut consume: impl FnMut(usize, Frame, std::time::Instant) -> Result<()>,
    ) -> Result<()> {
        let in_flight = in_flight.clamp(1, FRAMES_IN_FLIGHT);
        let mut done = 0;
        for i in 0..count {
            if self.in_flight() >= in_flight {
                let began = std::time::Instant::now();
                consume(done, self.finish()?, began)?;
                done += 1;
            }
            submit(self, i)?;
        }
        while self.in_flight() > 0 {
            let began = std::time::Instant::now();
            consume(done, self.finish()?, began)?;
            done += 1;
        }
        Ok(())
    }

    /// Plans, records and submits one frame of `scene` as posed now (the scene
    /// this renderer was made for, at any time) without waiting for the GPU:
    /// probes follow their reflectors, each round reads the previous one, and
    /// the main pass reads the last round that ran. `finish` returns it.
    pub fn submit(&mut self, scene: &Scene) -> Result<()> {
        let cpu_start = std::time::Instant::now();
        if self.in_flight() >= self.slots.len() {
            return Err(Error::BadInput(format!(
                "{} frames are in flight already: finish one before submitting another",
                self.in_flight()
            )));
        }
        let options = PlanOptions {
            no_skip: scene.render.no_skip,
            // With `converge` the rounds that run depend on the probes' content:
            // nothing is reused across frames.
            history: self.history.clone().filter(|_| scene.render.converge.is_none()),
            frame: self.submitted,
        };
        let plan = FramePlan::with_options(scene, &options);
        // The renderer was made for every face of every probe (the plan of
        // `--no-skip`); a frame may need fewer rounds, never more.
        if plan.probes.len() != self.plan.probes.len() || plan.planned_rounds > self.plan.planned_rounds {
            return Err(Error::BadInput(format!(
                "{}: the scene's mirrors or bounces changed since the renderer was made",
                scene.path.display()
            )));
        }
        let data = FrameData::build(scene, &plan);
        self.prepare_targets(&plan)?;
        let plan_ms = cpu_start.elapsed().as_secs_f64() * 1e3;
        let k = (self.submitted % self.slots.len() as u64) as usize;
        self.write_slot(k, scene, &data)?;
        // Host writes to the slot's buffers are visible to the submissions below
        // (vkQueueSubmit is a host-to-device memory dependency).
        let pending = match scene.render.converge {
            None => self.submit_whole(k, &plan, &data, cpu_start)?,
            Some(eps) => self.submit_converging(k, &plan, &data, eps, cpu_start)?,
        };
        log::debug!(
            "frame {}: planned and recorded in {:.1} ms, submitted after {:.1} ms",
            self.submitted,
            pending.cpu_ms,
            cpu_start.elapsed().as_secs_f64() * 1e3
        );
        self.slots[k].pending = Some(Pending {
            ssaa: scene.render.ssaa,
            plan_ms,
            ..pending
        });
        // What the probes hold once this frame has run.
        self.history = Some(plan.history.clone());
        self.main_read_slot = plan.main_read_slot;
        self.probe_levels = plan.probes.iter().map(|p| p.level).collect();
        self.submitted += 1;
        Ok(())
    }

    /// Makes the attachments of every probe level this plan renders into
    /// and, multiview, the passes and pipelines of every view mask it narrows
    /// a probe to (each once for the renderer's life).
    fn prepare_targets(&mut self, plan: &FramePlan) -> Result<()> {
        for (_, render) in plan.renders().filter(|(_, r)| plan.probes[r.probe].planar.is_none()) {
            let mask = render.faces;
            self.probes
                .ensure(&self.device, mask, plan.probes[render.probe].level)?;
            if self.probes.strategy != Strategy::Multiview
                || mask == plan::ALL_FACES
                || self.passes.narrowed.contains_key(&mask)
            {
                continue;
            }
            let Some(pass) = self.probes.narrowed_pass(mask) else {
                continue;
            };
            let kind = ViewKind {
                name: &format!("probe multiview {mask:06b}"),
                variant: "_multiview",
                front_face: vk::FrontFace::CLOCKWISE,
            };
            let pipelines =
                ViewPipelines::new(&self.device, &kind, &self.passes.fragments.0, &self.passes.layout, pass)?;
            self.passes.narrowed.insert(mask, pipelines);
        }
        Ok(())
    }

    /// Fills slot `k`'s buffers for this frame. Its last frame has finished
    /// (`finish` waited for it), so the GPU reads none of them.
    fn write_slot(&mut self, k: usize, scene: &Scene, data: &FrameData) -> Result<()> {
        let slot = &mut self.slots[k];
        let posed = Some(scene.time).filter(|_| scene.is_animated());
        if let (Some(bvh), true) = (&mut slot.bvh, posed != slot.bvh_time) {
            // Objects and the eye moved: the camera-relative BVH is rebuilt (a
            // still scene keeps the one built with the renderer).
            bvh.rewrite(&Bvh::build(scene, scene.camera.eye))?;
            slot.bvh_time = posed;
        }
        rewrite(&mut slot.frame_uniforms, &[data.frame])?;
        rewrite(&mut slot.views, &data.views)?;
        rewrite(&mut slot.draws, &data.draws)
    }

    /// Every round and the main pass in one submission, timed by timestamps.
    fn submit_whole(
        &self,
        k: usize,
        plan: &FramePlan,
        data: &FrameData,
        cpu_start: std::time::Instant,
    ) -> Result<Pending> {
        let planned = plan.rounds.len();
        let slot = &self.slots[k];
        let mut cpu_ms = 0.0;
        let stamper = Stamper::new(slot.timestamps.as_ref());
        let ((), serial) = self.device.submit(&format!("frame {}", self.submitted), |cmd| {
            if let Some(t) = &slot.timestamps {
                t.reset(cmd);
            }
            stamper.stamp(cmd);
            for round in 0..planned {
                let start = stamper.last();
                self.record_round(cmd, slot, plan, data, round, &stamper);
                stamper.pass(cmd, format!("round {}", round + 1), PassKind::Round, start);
            }
            self.record_main(cmd, slot, data, plan.main_read_slot, &stamper);
            if let Some(t) = &slot.timestamps {
                t.copy_results(cmd, stamper.stamps_written());
            }
            cpu_ms = cpu_start.elapsed().as_secs_f64() * 1e3;
            Ok(())
        })?;
        let stamps = stamper.stamps_written();
        Ok(Pending {
            serial,
            ssaa: 1,
            work: plan.work(self.probes.strategy, planned),
            rounds: RoundsReport {
                run: planned,
                planned,
                changes: Vec::new(),
                reason: plan.describe(),
            },
            cpu_ms,
            plan_ms: 0.0,
            passes: stamper.into_passes(),
            stamps,
            gpu_sums_passes: false,
        })
    }

    /// `converge`: one submission per round, each followed by a read-back of
    /// the probes it changed, until a round changes no texel by more than `eps`.
    /// Waits for the GPU between rounds; only the main pass is left in flight.
    fn submit_converging(
        &self,
        k: usize,
        plan: &FramePlan,
        data: &FrameData,
        eps: f64,
        cpu_start: std::time::Instant,
    ) -> Result<Pending> {
        let planned = plan.rounds.len();
        let slot = &self.slots[k];
        let mut changes = Vec::new();
        let mut run = 0;
        // One stamper over every submission; the frame's GPU time is then the
        // sum of its passes, not the span that holds the read-backs too.
        let stamper = Stamper::new(slot.timestamps.as_ref());
        let begin = |cmd: &Cmd<'_>| {
            if stamper.stamps_written() == 0 {
                if let Some(t) = &slot.timestamps {
                    t.reset(cmd);
                }
            }
            stamper.stamp(cmd)
        };
        while run < planned {
            self.device.submit_and_wait("bounce round", |cmd| {
                let start = begin(cmd);
                self.record_round(cmd, slot, plan, data, run, &stamper);
                stamper.pass(cmd, format!("round {}", run + 1), PassKind::Round, start);
                Ok(())
            })?;
            run += 1;
            if run >= 2 {
                let change = self.round_change(plan, &plan.rounds[run - 1])?;
                changes.push(change);
                if change <= eps as f32 {
                    break;
                }
            }
        }
        let read = run.checked_sub(1).map(|last| plan.rounds[last].write_slot);
        let ((), serial) = self.device.submit("main pass", |cmd| {
            begin(cmd);
            self.record_main(cmd, slot, data, read, &stamper);
            if let Some(t) = &slot.timestamps {
                t.copy_results(cmd, stamper.stamps_written());
            }
            Ok(())
        })?;
        let stamps = stamper.stamps_written();
        let reason = match changes.last() {
            Some(&c) if run < planned || c <= eps as f32 => format!(
                "converged after {run} round(s): the last changed no probe texel by more than {c:.3e} <= {eps:e}"
            ),
            _ => plan.describe(),
        };
        Ok(Pending {
            serial,
            ssaa: 1,
            work: plan.work(self.probes.strategy, run),
            rounds: RoundsReport {
                run,
                planned,
                changes,
                reason,
            },
            cpu_ms: cpu_start.elapsed().as_secs_f64() * 1e3,
            plan_ms: 0.0,
            passes: stamper.into_passes(),
            stamps,
            gpu_sums_passes: true,
        })
    }

    /// Waits for the oldest frame in flight and returns it.
    pub fn finish(&mut self) -> Result<Frame> {
        if self.in_flight() == 0 {
            return Err(Error::BadInput("finish() with no frame in flight".into()));
        }
        let k = (self.finished % self.slots.len() as u64) as usize;
        let slot = &mut self.slots[k];
        let p = slot.pending.take().expect("a slot in flight has a pending frame");
        let waited = std::time::Instant::now();
        self.device.wait(p.serial)?;
        log::debug!(
            "frame {}: waited {:.1} ms for the GPU",
            self.finished,
            waited.elapsed().as_secs_f64() * 1e3
        );
        self.finished += 1;
        let mut timing = FrameTiming {
            cpu_ms: p.cpu_ms,
            plan_ms: p.plan_ms,
            ..Default::default()
        };
        if let (true, Some(t)) = (p.stamps > 0, &slot.timestamps) {
            let ns = t.read(p.stamps);
            timing.passes = pass_timings(&p.passes, &ns);
            let of = |kind: PassKind| timing.passes.iter().filter(move |t| t.kind == kind).map(|t| t.gpu_ms);
            timing.round_gpu_ms = of(PassKind::Round).collect();
            timing.main_gpu_ms = Some(of(PassKind::Main).sum());
            timing.gpu_ms = if p.gpu_sums_passes {
                Some(timing.round_gpu_ms.iter().sum::<f64>() + timing.main_gpu_ms.unwrap_or(0.0))
            } else {
                ns.last().map(|n| n / 1e6)
            };
        }
        let rgba = if self.main.sampled {
            Vec::new()
        } else {
            main_pass::pixels(&slot.readback)
        };
        let what = format!(
            "frame {} (the main pass at {}x{}, {}x supersampled)",
            self.finished - 1,
            self.main.width,
            self.main.height,
            p.ssaa
        );
        crate::output::first_not_finite(self.main.width, rgba.chunks_exact(4), 3, &what)?;
        Ok(Frame {
            width: self.main.width,
            height: self.main.height,
            lookups: LookupCounts::of(&rgba),
            rgba,
            ssaa: p.ssaa,
            faces_rendered: p.work.faces_rendered,
            work: p.work,
            rounds: p.rounds,
            timing,
        })
    }

    /// What a pass binds: the frame's scene set and the set of the probe slot
    /// it samples (any, when it samples none).
    fn inputs<'a>(&'a self, slot: &FrameSlot, pipelines: &'a ViewPipelines, read: Option<usize>) -> ViewInputs<'a> {
        let probes = slot.probe_sets[read.unwrap_or(slot.probe_sets.len() - 1)];
        ViewInputs {
            pipelines,
            layout: &self.passes.layout,
            sets: [slot.scene_set, probes],
            meshes: &self.meshes,
        }
    }

    /// Records round `round` (0-based) of the plan: every probe render it
    /// holds, reading the probes as round - 1 left them.
    fn record_round(
        &self,
        cmd: &Cmd<'_>,
        slot: &FrameSlot,
        plan: &FramePlan,
        data: &FrameData,
        round: usize,
        stamper: &Stamper<'_>,
    ) {
        let r = &plan.rounds[round];
        let inputs = self.inputs(slot, &self.passes.probe, r.read_slot);
        let first_render: usize = plan.rounds[..round].iter().map(|r| r.renders.len()).sum();
        cmd.begin_label(&format!("round {}", round + 1));
        for (j, render) in r.renders.iter().enumerate() {
            let index = first_render + j;
            let calls = &data.render_calls[index];
            let probe = &plan.probes[render.probe];
            let first_view = first_face_view(self.planar.count, index);
            if let (Some(p), Some(pipelines)) = (&probe.planar, &self.passes.planar) {
                let twice = p.camera.view.determinant() > 0.0;
                let inputs = self.inputs(slot, &pipelines[twice as usize], r.read_slot);
                let at = (p.index, r.number, r.write_slot);
                // Its camera's own view, the one its mirrors' viewers name.
                let view = frame_data::planar_view(p.index);
                self.planar
                    .record(cmd, at, (view, p.footprint), calls, &inputs, stamper);
                continue;
            }
            let target = (r.number, r.write_slot, probe.level, probe.depth);
            // A narrowed multiview pass draws with the pipelines of its view mask.
            let narrowed = self
                .passes
                .narrowed
                .get(&render.faces)
                .map(|p| self.inputs(slot, p, r.read_slot));
            let inputs = narrowed.as_ref().unwrap_or(&inputs);
            self.probes
                .record(cmd, render, target, first_view, calls, inputs, stamper);
            let reflector = &self.plan.probes[render.probe].reflector;
            if let (Some(p), true) = (&self.prefilter, self.rough[*reflector]) {
                let name = format!("{} round {}", self.names[render.probe], r.number);
                p.record(cmd, (r.write_slot, render.probe), &name, stamper);
            }
        }
        cmd.end_label();
    }

    /// The main pass, sampling the probes of slot `read`.
    fn record_main(
        &self,
        cmd: &Cmd<'_>,
        slot: &FrameSlot,
        data: &FrameData,
        read: Option<usize>,
        stamper: &Stamper<'_>,
    ) {
        let inputs = self.inputs(slot, &self.passes.main, read);
        self.main.record(cmd, data, &inputs, &slot.readback, stamper);
    }

    /// The largest change of any texel channel between what `round` wrote and
    /// what the round before left, over the probes it rendered. Read back to the
    /// CPU: `--converge` is a measurement, not a fast path.
    fn round_change(&self, plan: &FramePlan, round: &Round) -> Result<f32> {
        let mut worst = 0.0f32;
        let Some(before) = round.read_slot else {
            return Ok(worst);
        };
        for r in &round.renders {
            let level = plan.probes[r.probe].level;
            let a = self.probes.read_back(r.probe, before, level)?;
            let b = self.probes.read_back(r.probe, round.write_slot, level)?;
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

    /// The faces of probe `index` (in plan order) as the last finished frame's
    /// main pass saw them: six RGBA f32 images of `cube_size` squared, +X, -X,
    /// +Y, -Y, +Z, -Z. Only with no frame in flight (they share the probes).
    pub fn read_probe(&self, index: usize) -> Result<Vec<Vec<f32>>> {
        if self.in_flight() > 0 {
            return Err(Error::BadInput("read_probe() with frames in flight".into()));
        }
        let level = self.probe_level(index);
        self.probes.read_back(index, self.main_read_slot.unwrap_or(0), level)
    }

    /// Forgets what the probes hold: the next frame renders them whatever
    /// moved (the benchmark times frames of a moving scene this way).
    pub fn forget_probes(&mut self) {
        self.history = None;
    }

    /// Test only: leaves out one barrier (between a per-face probe's distance
    /// conversion and its next face's pass, lookup "hybrid"), so that a test can
    /// show that synchronization validation reports the hazard.
    #[doc(hidden)]
    pub fn drop_barrier_for_test(&mut self) {
        self.probes.drop_distance_barrier = true;
    }

    /// The strategy probes are rendered with (after any fallback).
    pub fn strategy(&self) -> Strategy {
        self.probes.strategy
    }

    /// Lookup "hybrid": probe `index`'s stored distances from its centre, as
    /// the main pass saw them (six faces of `probe_size() >> probe_level`
    /// texels, +inf where nothing was rendered); None for other lookups.
    pub fn read_distances(&self, index: usize) -> Result<Option<Vec<Vec<f32>>>> {
        self.read_distance_pyramid(index, 0, false)
    }

    /// As `read_distances`, `above` levels up the pyramid (each texel the
    /// min, or with `max` the max, of its four below and their neighbours).
    pub fn read_distance_pyramid(&self, index: usize, above: u32, max: bool) -> Result<Option<Vec<Vec<f32>>>> {
        if self.in_flight() > 0 {
            return Err(Error::BadInput("read_distances() with frames in flight".into()));
        }
        let slot = self.main_read_slot.unwrap_or(0);
        let level = self.probe_level(index) + above;
        self.probes.read_distances((index, slot), level, max)
    }

    /// `Output::Sampled`: the main pass's colour (RGBA32F at the supersampled
    /// size, rows top to bottom), in SHADER_READ_ONLY_OPTIMAL once the last
    /// submitted frame's main pass is done; a pass submitted after that frame
    /// may sample it. The next frame's main pass waits for such reads (its
    /// render pass's incoming dependency covers fragment shaders).
    pub fn main_color(&self) -> (vk::ImageView, u32, u32) {
        (self.main.color_view, self.main.width, self.main.height)
    }

    /// The face size of mip level 0 (every probe's, unless `cube_size = "auto"`).
    pub fn probe_size(&self) -> u32 {
        self.probes.size
    }

    /// The mip level probe `index` was last rendered at (0 unless
    /// `cube_size = "auto"`); its faces are `probe_size() >> level` texels.
    pub fn probe_level(&self, index: usize) -> u32 {
        self.probe_levels.get(index).copied().unwrap_or(0)
    }
}
