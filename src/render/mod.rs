//! The rasterizer: the dynamic cubemap technique. Plans a frame, fills the
//! GPU's per-frame data, records the probe faces and the main pass, and reads
//! the picture back, with up to `FRAMES_IN_FLIGHT` frames on the GPU at once.

pub mod brdf;
pub mod frame;
pub mod gpu;
pub mod limits;
pub mod plan;
mod report;
pub mod self_bvh;
mod slot;

use slot::{rewrite, FrameSlot, Pending};

pub use report::{Frame, FrameTiming, LookupCounts, RoundProbe, RoundsReport};

use crate::error::{Error, Result};
use crate::gpu_scene::bvh::Bvh;
use crate::gpu_scene::camera::level_size;
use crate::gpu_scene::mesh::GpuMeshes;
use crate::gpu_scene::{scene_set_bindings, GpuScene};
use crate::scene::{Lookup, Scene, Strategy};
use crate::vk::timing::Timestamps;
use crate::vk::{Buffer, Cmd, DescriptorPool, DescriptorSetLayout, Device};
use ash::vk;
use frame::data::FrameData;
use frame::passes::{Op, PassKind, PassList, PassOptions};
use gpu::main_pass::MainTarget;
use gpu::planar::PlanarTargets;
use gpu::prefilter::Prefilter;
use gpu::probe::ProbeTargets;
pub use gpu::record::DroppedBarrier;
use gpu::record::{Pipelines, Recorder};
use gpu::sets;
use gpu::timing::{pass_timings, Stamper};
use gpu::trace_pass::{self, RayPasses};
use gpu::view::{MirrorRays, ViewKind, ViewPipelines};
use self_bvh::SelfBvh;

use plan::{FramePlan, PlanOptions, ProbeHistory, Round};
use std::sync::Arc;

/// Frames that may be on the GPU at once: frame N + 1 is planned and recorded
/// while frame N renders. Each has its own buffers, descriptor sets, read-back
/// buffer and timestamps; the probes and render targets are shared (the render
/// passes' dependencies order one frame's use before the next one's).
pub const FRAMES_IN_FLIGHT: usize = 2;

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
    pipelines: Pipelines,
    /// Lookup "hybrid": the march and trace passes after the main pass (each
    /// frame slot holds their lists).
    ray_passes: Option<RayPasses>,
    /// The mirrors that trace themselves first: their meshes' trees (None:
    /// no such mirror, and nothing bound).
    self_bvh: Option<SelfBvh>,
    /// Test only: a derived barrier to leave out (`drop_barrier_for_test`).
    dropped_barrier: Option<DroppedBarrier>,
    /// `capture_rounds`: each round submitted alone and its probes read back.
    capture_rounds: bool,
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

/// Rough mirrors' prefilter (when a probe's reflector is rough) and the DFG
/// table (a placeholder without rough mirrors).
fn rough_targets(
    device: &Arc<Device>,
    scene: &Scene,
    plan: &FramePlan,
    probes: &mut ProbeTargets,
) -> Result<(Option<Prefilter>, Buffer)> {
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
    // Every rough mirror's split sum reads it, with a probe or without one
    // (bounces 0: the environment prefiltered in the shader).
    let dfg = if scene.objects.iter().any(|o| o.material.roughness > 0.0) {
        gpu::prefilter::dfg_buffer(device)?
    } else {
        Buffer::with_data(device, "no DFG table", &[0; 16], vk::BufferUsageFlags::STORAGE_BUFFER)?
    };
    Ok((prefilter, dfg))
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
        limits::check_rough(scene)?;
        for line in limits::self_reflections_left_out(scene) {
            log::warn!("{line}");
        }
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
        let sizes = (scene.render.cube_size, plan::sizing::probe_levels(&scene.render));
        let hybrid = scene.render.lookup == Lookup::Hybrid;
        let mut probes = ProbeTargets::new(device, strategy, sizes, &names, plan.slot_count(), hybrid)?;
        let (prefilter, dfg) = rough_targets(device, scene, &plan, &mut probes)?;
        let planar_names: Vec<String> = plan
            .probes
            .iter()
            .filter(|p| p.planar.is_some())
            .map(|p| scene.objects[p.reflector].name.clone())
            .collect();
        let planar = PlanarTargets::new(device, plan.planar_extent, &planar_names, plan.slot_count())?;
        let rays = mirror_rays(&device.info, scene);
        let trace_pass = rays == MirrorRays::Deferred;
        let main = MainTarget::new(
            device,
            scene.render.width * scene.render.ssaa,
            scene.render.height * scene.render.ssaa,
            output == Output::Sampled,
            trace_pass,
        )?;
        let tracing = scene.render.lookup.traces();
        let self_bvh = SelfBvh::new(device, scene)?;
        let mut stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        if trace_pass {
            stages |= vk::ShaderStageFlags::COMPUTE;
        }
        let mut scene_bindings = scene_set_bindings(stages, tracing);
        if trace_pass {
            scene_bindings.extend(trace_pass::ray_list_bindings());
        }
        // Set 0 (SET_SCENE) and set 1 (SET_TECHNIQUE), in that order.
        let set_layouts = [
            DescriptorSetLayout::new(device, "scene set", &scene_bindings)?,
            DescriptorSetLayout::new(device, "raster set", &sets::raster_set_bindings(self_bvh.is_some()))?,
        ];
        let pipelines = Pipelines::new(
            device,
            strategy,
            (rays, self_bvh.is_some()),
            &set_layouts,
            (&probes, &planar),
            &main,
        )?;
        let ray_passes = if trace_pass {
            Some(RayPasses::new(device, &set_layouts, &main, self_bvh.is_some())?)
        } else {
            None
        };
        let rough: Vec<bool> = scene.objects.iter().map(|o| o.material.roughness > 0.0).collect();
        // The most stamps a frame writes: every pass of the plan that skips
        // nothing, in one submission per round and one for the main pass.
        let options = pass_options(strategy, scene, (&rough, &names), trace_pass);
        let list = PassList::build(&plan, &probes.layout, &options);
        let stamps = list.stamp_count(plan.rounds.len() + 1);
        let (pool, slots) = FrameSlot::all(
            device,
            (scene, &plan, &gpu, self_bvh.as_ref()),
            &set_layouts,
            (&probes, &planar, &main),
            (prefilter.as_ref(), &dfg),
            (stamps, trace_pass),
            FRAMES_IN_FLIGHT,
        )?;
        Ok(Renderer {
            device: device.clone(),
            plan,
            _gpu: gpu,
            meshes,
            probes,
            planar,
            prefilter,
            _dfg: dfg,
            rough,
            names,
            main,
            pipelines,
            ray_passes,
            self_bvh,
            dropped_barrier: None,
            capture_rounds: false,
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
        let roots = self.self_bvh.as_ref().map_or(&[][..], |b| &b.roots);
        let data = FrameData::build(scene, &plan, roots);
        let list = self.pass_list(&plan, scene);
        self.prepare_targets(&list)?;
        let plan_ms = cpu_start.elapsed().as_secs_f64() * 1e3;
        let k = (self.submitted % self.slots.len() as u64) as usize;
        self.write_slot(k, scene, &data)?;
        let per_round = scene.render.converge.is_some() || self.capture_rounds;
        let submissions = if per_round { list.rounds.len() + 1 } else { 1 };
        self.ensure_stamps(k, list.stamp_count(submissions))?;
        // Host writes to the slot's buffers are visible to the submissions below
        // (vkQueueSubmit is a host-to-device memory dependency).
        let pending = match (scene.render.converge, per_round) {
            (None, false) => self.submit_whole(k, (&plan, &list), &data, cpu_start)?,
            // Capturing alone: every planned round runs (no change is <= -1).
            (eps, _) => self.submit_converging(k, (scene, &plan, &list), &data, eps.unwrap_or(-1.0), cpu_start)?,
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

    /// Makes the attachments of every probe level the list renders into
    /// and, multiview, the passes and pipelines of every view mask it narrows
    /// a probe to (each once for the renderer's life).
    fn prepare_targets(&mut self, list: &PassList) -> Result<()> {
        for pass in &list.passes {
            let Op::Probe { faces, level, .. } = pass.op else {
                continue;
            };
            self.probes.ensure(&self.device, faces, level)?;
            if self.pipelines.narrowed.contains_key(&faces) {
                continue;
            }
            let Some(pass) = self.probes.narrowed_pass(faces) else {
                continue;
            };
            let kind = ViewKind {
                name: &format!("probe multiview {faces:06b}"),
                variant: "_multiview",
                front_face: vk::FrontFace::CLOCKWISE,
            };
            let p = &self.pipelines;
            let pipelines = ViewPipelines::new(&self.device, &kind, &p.fragments.0, &p.layout, pass)?;
            self.pipelines.narrowed.insert(faces, pipelines);
        }
        Ok(())
    }

    /// Slot `k`'s timestamps hold at least `stamps` (its last frame has
    /// finished): the count comes from the pass list, so a frame never
    /// writes past its pool.
    fn ensure_stamps(&mut self, k: usize, stamps: u32) -> Result<()> {
        let slot = &mut self.slots[k];
        if slot.timestamps.as_ref().is_some_and(|t| t.capacity() < stamps) {
            slot.timestamps = Timestamps::new(&self.device, &format!("frame {k} timestamps"), stamps)?;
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

    /// The passes of `plan`, a plan of `scene`.
    fn pass_list(&self, plan: &FramePlan, scene: &Scene) -> PassList {
        let options = pass_options(
            self.probes.strategy,
            scene,
            (&self.rough, &self.names),
            self.ray_passes.is_some(),
        );
        PassList::build(plan, &self.probes.layout, &options)
    }

    /// What slot `k`'s frame records with.
    fn recorder<'a>(&'a self, k: usize, data: &'a FrameData) -> Recorder<'a> {
        let slot = &self.slots[k];
        Recorder {
            pipelines: &self.pipelines,
            meshes: &self.meshes,
            probes: &self.probes,
            planar: &self.planar,
            prefilter: self.prefilter.as_ref(),
            main: &self.main,
            data,
            scene_set: slot.scene_set,
            probe_sets: &slot.probe_sets,
            readback: &slot.readback,
            trace: self.ray_passes.as_ref().zip(slot.lists.as_ref()),
            dropped_barrier: self.dropped_barrier,
        }
    }

    /// Records round `k` (0-based) of `list`, labelled and timed as a whole.
    fn record_round(
        &self,
        cmd: &Cmd<'_>,
        (recorder, stamper): (&Recorder<'_>, &Stamper<'_>),
        list: &PassList,
        k: usize,
    ) {
        let name = format!("round {}", list.rounds[k].number);
        let start = stamper.last();
        cmd.begin_label(&name);
        let triangles = recorder.record(cmd, list.round(k), stamper);
        cmd.end_label();
        stamper.pass(cmd, name, PassKind::Round, start, triangles);
    }

    /// Every round and the main pass in one submission, timed by timestamps.
    fn submit_whole(
        &self,
        k: usize,
        (plan, list): (&FramePlan, &PassList),
        data: &FrameData,
        cpu_start: std::time::Instant,
    ) -> Result<Pending> {
        let planned = plan.rounds.len();
        let slot = &self.slots[k];
        let mut cpu_ms = 0.0;
        let stamper = Stamper::new(slot.timestamps.as_ref());
        let recorder = self.recorder(k, data);
        let ((), serial) = self.device.submit(&format!("frame {}", self.submitted), |cmd| {
            if let Some(t) = &slot.timestamps {
                t.reset(cmd);
            }
            stamper.stamp(cmd);
            for round in 0..planned {
                self.record_round(cmd, (&recorder, &stamper), list, round);
            }
            recorder.record(cmd, list.after_rounds(), &stamper);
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
            round_probes: Vec::new(),
        })
    }

    /// `converge`: one submission per round, each followed by a read-back of
    /// the probes it changed, until a round changes no texel by more than `eps`.
    /// Waits for the GPU between rounds; only the main pass is left in flight.
    fn submit_converging(
        &self,
        k: usize,
        (scene, plan, list): (&Scene, &FramePlan, &PassList),
        data: &FrameData,
        eps: f64,
        cpu_start: std::time::Instant,
    ) -> Result<Pending> {
        let planned = plan.rounds.len();
        let slot = &self.slots[k];
        let mut changes = Vec::new();
        let mut round_probes = Vec::new();
        let mut run = 0;
        // One stamper over every submission; the frame's GPU time is then the
        // sum of its passes, not the span that holds the read-backs too.
        let stamper = Stamper::new(slot.timestamps.as_ref());
        let recorder = self.recorder(k, data);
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
                begin(cmd);
                self.record_round(cmd, (&recorder, &stamper), list, run);
                Ok(())
            })?;
            run += 1;
            if self.capture_rounds {
                let round = &plan.rounds[run - 1];
                for r in &round.renders {
                    let probe = &plan.probes[r.probe];
                    let (faces, size, planar) = match probe.planar {
                        Some(planar) => {
                            let image = self.planar.read_back(planar.index, round.write_slot)?;
                            (vec![image], (self.planar.width, self.planar.height), true)
                        }
                        None => {
                            let side = level_size(self.probes.size, probe.level);
                            let faces = self.probes.read_back(r.probe, round.write_slot, probe.level)?;
                            (faces, (side, side), false)
                        }
                    };
                    round_probes.push(RoundProbe {
                        round: run,
                        probe: r.probe,
                        faces,
                        size,
                        planar,
                    });
                }
            }
            if run >= 2 && eps >= 0.0 {
                let change = self.round_change(plan, &plan.rounds[run - 1])?;
                changes.push(change);
                if change <= eps as f32 {
                    break;
                }
            }
        }
        // The main pass reads the last round that ran: the list of the
        // rounds that ran gives its dependencies.
        let ran = (run < planned).then(|| {
            let mut ran = plan.clone();
            ran.rounds.truncate(run);
            ran.main_read_slot = ran.rounds.last().map(|r| r.write_slot);
            self.pass_list(&ran, scene)
        });
        let main = ran.as_ref().unwrap_or(list).after_rounds();
        let ((), serial) = self.device.submit("main pass", |cmd| {
            begin(cmd);
            recorder.record(cmd, main, &stamper);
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
            round_probes,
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
            gpu::main_pass::pixels(&slot.readback)
        };
        let what = format!(
            "frame {} (the main pass at {}x{}, {}x supersampled)",
            self.finished - 1,
            self.main.width,
            self.main.height,
            p.ssaa
        );
        crate::output::first_not_finite(self.main.width, rgba.chunks_exact(4), 3, &what)?;
        let lookups = LookupCounts {
            rays: slot.lists.as_ref().map(|l| l.rays.count().0),
            ..LookupCounts::of(&rgba)
        };
        Ok(Frame {
            width: self.main.width,
            height: self.main.height,
            lookups,
            rgba,
            ssaa: p.ssaa,
            faces_rendered: p.work.faces_rendered,
            work: p.work,
            rounds: p.rounds,
            timing,
            round_probes: p.round_probes,
        })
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

    /// Rough mirrors: level `level` of probe `index`'s prefiltered cube as
    /// the last finished frame's main pass saw it (level l holds roughness
    /// l / (levels - 1)), six RGBA f32 faces; None without a prefilter or
    /// past its last level. Only with no frame in flight.
    pub fn read_prefiltered(&self, index: usize, level: u32) -> Result<Option<Vec<Vec<f32>>>> {
        if self.in_flight() > 0 {
            return Err(Error::BadInput("read_prefiltered() with frames in flight".into()));
        }
        match &self.prefilter {
            Some(p) if level < p.levels => Ok(Some(p.read_back((self.main_read_slot.unwrap_or(0), index), level)?)),
            _ => Ok(None),
        }
    }

    /// Forgets what the probes hold: the next frame renders them whatever
    /// moved (the benchmark times frames of a moving scene this way).
    pub fn forget_probes(&mut self) {
        self.history = None;
    }

    /// Submits each bounce round alone and reads its probes back as
    /// it left them, into `Frame::round_probes` (`render --dump-probes`): a
    /// measurement path, waiting for the GPU after every round.
    pub fn capture_rounds(&mut self, on: bool) {
        self.capture_rounds = on;
    }

    /// Test only: leaves out one derived barrier (lookup "hybrid"), so that a
    /// test can show that synchronization validation reports the hazard.
    #[doc(hidden)]
    pub fn drop_barrier_for_test(&mut self, which: DroppedBarrier) {
        self.dropped_barrier = Some(which);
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

    /// Lookup "hybrid" with a trace pass: the rays the last finished frame's
    /// march pass listed for it (None without a trace pass).
    pub fn ray_list(&self) -> Result<Option<Vec<trace_pass::ListedRay>>> {
        Ok(self.finished_rays("ray_list()")?.map(|r| r.rays.rays()))
    }

    /// Lookup "hybrid" with a trace pass: the mirror rays the last finished
    /// frame's main pass listed for the march pass (None without one).
    pub fn march_list(&self) -> Result<Option<Vec<trace_pass::ListedMarch>>> {
        Ok(self.finished_rays("march_list()")?.map(|r| r.marches.listed_marches()))
    }

    /// The lists of the last finished frame (`what` asks for them).
    fn finished_rays(&self, what: &str) -> Result<Option<&trace_pass::FrameRays>> {
        if self.in_flight() > 0 || self.finished == 0 {
            return Err(Error::BadInput(format!(
                "{what} needs a finished frame and none in flight"
            )));
        }
        let k = ((self.finished - 1) % self.slots.len() as u64) as usize;
        Ok(self.slots[k].lists.as_ref())
    }

    /// As `read_distances`, `above` levels up the pyramid (each texel the
    /// min, or with `max` the max, of its four below and their neighbours).
    /// The max pyramid's base (`above` 0) holds each cell's smoothness in
    /// its sign (`glsl/probe_distance.comp`): negative where the cell from
    /// that texel to the next three straddles a silhouette.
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
    /// `Output::Sampled`: the last finished frame's picture at the output
    /// size, read back from the GPU (the viewer's EXR screenshot). Only with
    /// no frame in flight, and after whatever sampled it has finished.
    pub fn read_sampled_image(&self, ssaa: u32) -> Result<crate::output::LinearImage> {
        if self.in_flight() > 0 || !self.main.sampled {
            return Err(Error::BadInput(
                "read_sampled_image() needs a sampled output and no frame in flight".into(),
            ));
        }
        let rgba = self.main.read_sampled()?;
        let image = crate::output::LinearImage::downsample(self.main.width, self.main.height, &rgba, ssaa);
        image.check_finite("the viewer's picture")?;
        Ok(image)
    }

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

/// What the pass list of a frame of `scene` needs besides its plan.
fn pass_options<'a>(
    strategy: Strategy,
    scene: &Scene,
    (rough, names): (&'a [bool], &'a [String]),
    trace_pass: bool,
) -> PassOptions<'a> {
    PassOptions {
        strategy,
        hybrid: scene.render.lookup == Lookup::Hybrid,
        rough,
        names,
        trace_pass,
    }
}

/// What the main pass's mirrors do with their rays: lookup "hybrid" defers
/// them to the march pass (and what the probes cannot answer to the trace
/// pass) where the device lets fragment shaders append to a list (and
/// `--trace-in-place` does not ask otherwise); lookup "trace" traces every
/// mirror pixel in place.
fn mirror_rays(info: &crate::vk::DeviceInfo, scene: &Scene) -> MirrorRays {
    match scene.render.lookup {
        Lookup::Hybrid if info.fragment_stores && !scene.render.trace_in_place => MirrorRays::Deferred,
        l if l.traces() => MirrorRays::InPlace,
        _ => MirrorRays::None,
    }
}
