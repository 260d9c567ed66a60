//! Recording a frame's pass list: one loop over the passes. Before each pass
//! it records the barrier its dependencies (`Pass::after`, derived by the
//! list) need, unless a render pass's subpass dependency or the distance
//! conversion's own layout transitions already meet them; after each timed
//! pass, a timestamp.

use super::main_pass::MainTarget;
use super::planar::PlanarTargets;
use super::prefilter::Prefilter;
use super::probe::ProbeTargets;
use super::timing::Stamper;
use super::trace_pass::{FrameRays, RayPasses};
use super::view::{Fragments, MirrorRays, ViewInputs, ViewKind, ViewPipelines, PUSH_CONSTANT_BYTES};
use crate::error::Result;
use crate::gpu_scene::mesh::GpuMeshes;
use crate::render::frame::data::FrameData;
use crate::render::frame::passes::{Access, Dependency, Op, Pass, Resource};
use crate::scene::Strategy;
use crate::vk::pipeline::PipelineLayout;
use crate::vk::{Buffer, Cmd, DescriptorSetLayout, Device};
use ash::vk;
use std::collections::HashMap;
use std::sync::Arc;

/// The pipelines every frame records with.
pub struct Pipelines {
    pub layout: PipelineLayout,
    pub main: ViewPipelines,
    pub probe: ViewPipelines,
    /// Multiview: the probe pipelines of each narrowed view mask, made with it.
    pub narrowed: HashMap<u8, ViewPipelines>,
    /// Planar probes (one view), when the scene has one: mirrored once
    /// (clockwise is front), and mirrored twice (counter-clockwise again).
    pub planar: Option<[ViewPipelines; 2]>,
    pub fragments: (Fragments, Option<Fragments>),
}

impl Pipelines {
    /// `rays`: what the main pass's mirrors do with the rays their probes
    /// cannot answer; `self_trace`: whether some mirror traces itself first.
    pub fn new(
        device: &Arc<Device>,
        strategy: Strategy,
        (rays, self_trace): (MirrorRays, bool),
        set_layouts: &[DescriptorSetLayout; 2],
        (probes, planar): (&ProbeTargets, &PlanarTargets),
        main: &MainTarget,
    ) -> Result<Pipelines> {
        let layout = PipelineLayout::new(
            device,
            "raster layout",
            &[&set_layouts[0], &set_layouts[1]],
            PUSH_CONSTANT_BYTES,
        )?;
        let fragments = Fragments::new(device, MirrorRays::None, self_trace)?;
        let main_fragments = if rays == MirrorRays::None {
            None
        } else {
            Some(Fragments::new(device, rays, self_trace)?)
        };
        let pipelines = |name: &str, variant, front_face, fragments, pass| {
            let kind = ViewKind {
                name,
                variant,
                front_face,
            };
            ViewPipelines::new(device, &kind, fragments, &layout, pass)
        };
        let ccw = vk::FrontFace::COUNTER_CLOCKWISE;
        let main_pipelines = pipelines(
            "main",
            "",
            ccw,
            main_fragments.as_ref().unwrap_or(&fragments),
            &main.render_pass,
        )?;
        let variant = match strategy {
            Strategy::PerFace => "",
            Strategy::Multiview => "_multiview",
            Strategy::Layered => "_layered",
        };
        let probe_name = format!("probe {}", strategy.name());
        let cw = vk::FrontFace::CLOCKWISE;
        let probe = pipelines(&probe_name, variant, cw, &fragments, &probes.render_pass)?;
        let planar = if planar.count > 0 {
            let pass = &planar.render_pass;
            Some([
                pipelines("planar probe", "", cw, &fragments, pass)?,
                pipelines("planar probe (mirrored twice)", "", ccw, &fragments, pass)?,
            ])
        } else {
            None
        };
        Ok(Pipelines {
            layout,
            main: main_pipelines,
            probe,
            narrowed: HashMap::new(),
            planar,
            fragments: (fragments, main_fragments),
        })
    }
}

/// What one frame's passes record with.
pub struct Recorder<'a> {
    pub pipelines: &'a Pipelines,
    pub meshes: &'a GpuMeshes,
    pub probes: &'a ProbeTargets,
    pub planar: &'a PlanarTargets,
    pub prefilter: Option<&'a Prefilter>,
    pub main: &'a MainTarget,
    pub data: &'a FrameData,
    /// Set 0 of the frame, and set 1 per probe slot it may sample, the last
    /// binding no probe.
    pub scene_set: vk::DescriptorSet,
    pub probe_sets: &'a [vk::DescriptorSet],
    pub readback: &'a Buffer,
    /// Lookup "hybrid": the march and trace passes and the frame's lists.
    pub trace: Option<(&'a RayPasses, &'a FrameRays)>,
    /// Test only: a derived barrier to leave out (`Renderer::drop_barrier_for_test`).
    pub dropped_barrier: Option<DroppedBarrier>,
}

/// A derived barrier a test leaves out, to show that synchronization
/// validation reports the hazard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DroppedBarrier {
    /// A per-face probe pass's wait for the conversion of the face before
    /// (it samples the distances that conversion wrote).
    Distances,
    /// The march pass's wait for the mirror rays the main pass appended.
    MarchList,
    /// The trace pass's wait for the rays the march pass appended.
    RayList,
}

impl Recorder<'_> {
    /// Records `passes` in order, each after its barrier and, when timed,
    /// followed by a stamp named after it.
    /// Returns the triangles they drew.
    pub fn record(&self, cmd: &Cmd<'_>, passes: &[Pass], stamper: &Stamper<'_>) -> u64 {
        let mut all = 0;
        for pass in passes {
            self.barrier(cmd, pass);
            let start = stamper.last();
            let triangles = self.record_pass(cmd, pass);
            all += triangles;
            if let Some(kind) = pass.timed {
                stamper.pass(cmd, pass.name.clone(), kind, start, triangles);
            }
        }
        all
    }

    /// Records one pass; returns the triangles it drew.
    fn record_pass(&self, cmd: &Cmd<'_>, pass: &Pass) -> u64 {
        let data = self.data;
        match pass.op {
            Op::Probe {
                render,
                cube,
                faces,
                face,
                level,
                first_view,
                read_slot,
                ..
            } => {
                // A narrowed multiview pass draws with the pipelines of its view mask.
                let pipelines = self.pipelines.narrowed.get(&faces).unwrap_or(&self.pipelines.probe);
                let inputs = self.inputs(pipelines, read_slot);
                let calls = &data.render_calls[render];
                let target = (cube, faces, face, level);
                self.probes
                    .record_pass(cmd, target, (first_view, calls), &inputs, &pass.name)
            }
            Op::Planar {
                render,
                layer,
                view,
                footprint,
                mirrored_twice,
                read_slot,
                ..
            } => {
                let Some(pipelines) = &self.pipelines.planar else {
                    return 0;
                };
                let inputs = self.inputs(&pipelines[mirrored_twice as usize], read_slot);
                let calls = &data.render_calls[render];
                self.planar
                    .record(cmd, (layer, view, footprint), calls, &inputs, &pass.name)
            }
            Op::Distance {
                cube,
                faces,
                level,
                depth,
                one_face_depth,
            } => {
                cmd.begin_label(&pass.name);
                self.probes
                    .record_distances(cmd, (cube, faces, level), depth, one_face_depth);
                cmd.end_label();
                0
            }
            Op::Pyramid { cube, level } => {
                cmd.begin_label(&pass.name);
                self.probes.record_pyramid(cmd, cube, level);
                cmd.end_label();
                0
            }
            Op::Prefilter { slot, probe } => {
                if let Some(p) = self.prefilter {
                    p.record(cmd, (slot, probe), &pass.name);
                }
                0
            }
            Op::Main { read_slot, copy } => {
                let inputs = self.inputs(&self.pipelines.main, read_slot);
                if let Some((_, rays)) = self.trace {
                    rays.record_clear(cmd);
                }
                self.main.record(cmd, data, &inputs, (self.readback, copy))
            }
            Op::March { read_slot } => {
                let (trace, rays) = self.trace.expect("a march pass has its pipeline and lists");
                cmd.begin_label(&pass.name);
                let sets = [self.scene_set, self.probe_set(read_slot)];
                trace.record_march(cmd, sets, &rays.marches, self.main);
                cmd.end_label();
                0
            }
            Op::Trace => {
                let (trace, rays) = self.trace.expect("a trace pass has its pipeline and ray list");
                cmd.begin_label(&pass.name);
                trace.record(cmd, [self.scene_set, self.probe_set(None)], &rays.rays, self.main);
                self.main.copy(cmd, self.readback);
                cmd.end_label();
                0
            }
        }
    }

    /// The set 1 of the probe slot `read` (the last, binding none, for none).
    fn probe_set(&self, read: Option<usize>) -> vk::DescriptorSet {
        self.probe_sets[read.unwrap_or(self.probe_sets.len() - 1)]
    }

    /// What a view pass binds: the frame's scene set and the set of the probe
    /// slot it samples (the last, binding none, when it samples none).
    fn inputs<'p>(&'p self, pipelines: &'p ViewPipelines, read: Option<usize>) -> ViewInputs<'p> {
        ViewInputs {
            pipelines,
            layout: &self.pipelines.layout,
            sets: [self.scene_set, self.probe_set(read)],
            meshes: self.meshes,
        }
    }

    /// One global barrier for every dependency of `pass` nothing else meets.
    fn barrier(&self, cmd: &Cmd<'_>, pass: &Pass) {
        // Test only: a pass forgets one thing it waits for.
        let dropped = |d: &Dependency| match self.dropped_barrier {
            Some(DroppedBarrier::Distances) => {
                matches!(pass.op, Op::Probe { face: Some(_), .. })
                    && (d.resource, d.from_access, d.to_access)
                        == (Resource::Distances, Access::ComputeWrite, Access::Fragment)
            }
            Some(DroppedBarrier::MarchList) => {
                matches!(pass.op, Op::March { .. })
                    && (d.resource, d.from_access) == (Resource::Marches, Access::FragmentWrite)
            }
            Some(DroppedBarrier::RayList) => {
                pass.op == Op::Trace && (d.resource, d.from_access) == (Resource::Rays, Access::ComputeWrite)
            }
            None => false,
        };
        let mut needed = pass
            .after
            .iter()
            .filter(|d| !met_elsewhere(d) && !dropped(d))
            .peekable();
        if needed.peek().is_none() {
            return;
        }
        let (src, dst) = barrier_scopes(needed);
        cmd.memory_barrier(src, dst);
    }
}

/// The source and destination (stages, accesses) of one barrier meeting
/// every dependency in `deps`.
type Scope = (vk::PipelineStageFlags, vk::AccessFlags);
fn barrier_scopes<'d>(deps: impl Iterator<Item = &'d Dependency>) -> (Scope, Scope) {
    let (mut src, mut dst) = (
        (vk::PipelineStageFlags::empty(), vk::AccessFlags::empty()),
        (vk::PipelineStageFlags::empty(), vk::AccessFlags::empty()),
    );
    for d in deps {
        let (stage, access) = scope(d.from_access);
        src.0 |= stage;
        // A read before a write needs its execution finished, nothing made visible.
        if d.from_access.writes() {
            src.1 |= access;
        }
        let (stage, access) = scope(d.to_access);
        dst.0 |= stage;
        dst.1 |= access;
    }
    (src, dst)
}

/// The stages and accesses of an access, as a barrier names them.
fn scope(access: Access) -> (vk::PipelineStageFlags, vk::AccessFlags) {
    type S = vk::PipelineStageFlags;
    type A = vk::AccessFlags;
    match access {
        Access::Attachment => (
            S::COLOR_ATTACHMENT_OUTPUT | S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS,
            A::COLOR_ATTACHMENT_WRITE | A::DEPTH_STENCIL_ATTACHMENT_WRITE,
        ),
        Access::Fragment => (S::FRAGMENT_SHADER, A::SHADER_READ),
        Access::ComputeRead => (S::COMPUTE_SHADER, A::SHADER_READ),
        Access::ComputeWrite => (S::COMPUTE_SHADER, A::SHADER_WRITE),
        Access::Transfer => (S::TRANSFER, A::TRANSFER_READ),
        Access::Clear => (S::TRANSFER, A::TRANSFER_WRITE),
        Access::FragmentWrite => (S::FRAGMENT_SHADER, A::SHADER_READ | A::SHADER_WRITE),
        Access::Indirect => (S::DRAW_INDIRECT, A::INDIRECT_COMMAND_READ),
    }
}

/// Whether a dependency is met without a barrier of the list's: by the
/// subpass dependencies every view render pass declares
/// (`RenderPass::with_color_load`), or by the distance conversion's layout
/// transitions of the probe depth image (`DistancePyramid::convert`).
pub fn met_elsewhere(d: &Dependency) -> bool {
    use Access::*;
    match (d.from_access, d.to_access) {
        // Incoming: earlier attachment writes, fragment-shader reads and copies
        // finish before the pass writes its attachments.
        (Attachment | Fragment | Transfer, Attachment) => true,
        // Outgoing: colour writes (not depth) visible to later fragment
        // shaders and copies.
        (Attachment, Fragment | Transfer) => {
            matches!(d.resource, Resource::Cubes(_) | Resource::Planar(_) | Resource::Main)
        }
        (Attachment, ComputeRead) | (ComputeRead, Attachment) => d.resource == Resource::ProbeDepth,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::frame::passes::Earlier;

    fn dep(resource: Resource, from_access: Access, to_access: Access) -> Dependency {
        Dependency {
            resource,
            from: Earlier::Pass(0),
            from_access,
            to_access,
        }
    }

    #[test]
    fn only_what_the_render_passes_and_the_conversion_order_goes_without_a_barrier() {
        use Access::*;
        use Resource::*;
        // The view render passes' incoming dependency: attachments after
        // earlier attachment writes, sampling and copies, colour or depth.
        for from in [Attachment, Fragment, Transfer] {
            assert!(met_elsewhere(&dep(Cubes(0), from, Attachment)));
            assert!(met_elsewhere(&dep(PlanarDepth, from, Attachment)));
        }
        // Their outgoing one: colour, not depth, to fragment shaders and copies.
        assert!(met_elsewhere(&dep(Cubes(1), Attachment, Fragment)));
        assert!(met_elsewhere(&dep(Main, Attachment, Transfer)));
        assert!(!met_elsewhere(&dep(ProbeDepth, Attachment, Fragment)));
        // The conversion's layout transitions order the probe depth, only it.
        assert!(met_elsewhere(&dep(ProbeDepth, Attachment, ComputeRead)));
        assert!(met_elsewhere(&dep(ProbeDepth, ComputeRead, Attachment)));
        assert!(
            !met_elsewhere(&dep(Cubes(0), Attachment, ComputeRead)),
            "the prefilter's read of a probe"
        );
        assert!(
            !met_elsewhere(&dep(Cubes(0), ComputeRead, Attachment)),
            "no compute stage in the incoming scope"
        );
        // Compute results are never met elsewhere.
        for to in [Fragment, ComputeRead, ComputeWrite] {
            assert!(!met_elsewhere(&dep(Distances, ComputeWrite, to)));
            assert!(!met_elsewhere(&dep(Prefiltered(0), ComputeWrite, to)));
        }
        assert!(!met_elsewhere(&dep(Distances, Fragment, ComputeWrite)));
    }

    #[test]
    fn a_barrier_names_the_stages_and_accesses_of_both_sides() {
        let (stage, access) = scope(Access::ComputeWrite);
        assert_eq!(
            (stage, access),
            (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_WRITE)
        );
        let (stage, access) = scope(Access::Fragment);
        assert_eq!(
            (stage, access),
            (vk::PipelineStageFlags::FRAGMENT_SHADER, vk::AccessFlags::SHADER_READ)
        );
        let (stage, access) = scope(Access::Attachment);
        assert!(stage
            .contains(vk::PipelineStageFlags::LATE_FRAGMENT_TESTS | vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT));
        assert!(
            access.contains(vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE | vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
        );
        assert!(stage.contains(vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS));
        assert_eq!(
            scope(Access::ComputeRead),
            (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_READ)
        );
        assert_eq!(
            scope(Access::Transfer),
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_READ)
        );
        // The ray list: emptied by a buffer update, appended to atomically by
        // fragment shaders (reads and writes), read as dispatch arguments.
        assert_eq!(
            scope(Access::Clear),
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE)
        );
        assert_eq!(
            scope(Access::FragmentWrite),
            (
                vk::PipelineStageFlags::FRAGMENT_SHADER,
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE
            )
        );
        assert_eq!(
            scope(Access::Indirect),
            (
                vk::PipelineStageFlags::DRAW_INDIRECT,
                vk::AccessFlags::INDIRECT_COMMAND_READ
            )
        );
        assert!(Access::Clear.writes() && Access::FragmentWrite.writes() && !Access::Indirect.writes());
        // One barrier: the writer's stage and write access on the source
        // side, the reader's on the destination; a read before a write
        // only waits (no access on the source side).
        let deps = [
            dep(Resource::Distances, Access::ComputeWrite, Access::Fragment),
            dep(Resource::Cubes(0), Access::ComputeRead, Access::Attachment),
        ];
        let (src, dst) = barrier_scopes(deps.iter());
        assert_eq!(src.0, vk::PipelineStageFlags::COMPUTE_SHADER);
        assert_eq!(src.1, vk::AccessFlags::SHADER_WRITE);
        assert!(dst
            .0
            .contains(vk::PipelineStageFlags::FRAGMENT_SHADER | vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT));
        assert!(!dst.0.contains(vk::PipelineStageFlags::COMPUTE_SHADER));
        assert!(dst
            .1
            .contains(vk::AccessFlags::SHADER_READ | vk::AccessFlags::COLOR_ATTACHMENT_WRITE));
    }
}
