//! The frame as a list of passes, built from the plan as plain data: each
//! pass says what it records, which images it reads and writes and how, its
//! profile name and whether a timestamp follows it. From the list come the
//! dependencies between passes (`Pass::after`, derived here, turned into
//! barriers by `gpu::record`), the timestamp count and the profile's names;
//! nothing downstream works the plan out again.

use super::layout::{first_face_view, planar_view, ProbeLayout};
use crate::gpu_scene::camera::{CubeFace, DepthRange};
use crate::render::plan::{FramePlan, ProbeRender, Round};
use crate::scene::Strategy;
use std::ops::Range;

/// What a timed pass is, as `cubeflect profile` reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PassKind {
    /// One cube face of a probe (per-face rendering).
    Face,
    /// All faces of a probe in one pass (multiview, layered).
    Probe,
    /// A planar probe: the scene from the camera mirrored in its plane.
    Planar,
    /// Lookup "hybrid": a probe's depth turned into distances, or the
    /// distance pyramid built above them.
    Distance,
    /// A bounce round: every pass in it.
    Round,
    /// The main view: its sky, its meshes and its read-back copy, as one
    /// figure (a timestamp inside a render pass cannot split it on a binning
    /// rasterizer).
    Main,
    /// Lookup "hybrid": the main pass's mirror rays marched through their
    /// probes' distances.
    March,
    /// Lookup "hybrid": the rays the probes could not answer, traced.
    Trace,
    /// A rough mirror's probe filtered into its roughness bands.
    Prefilter,
}

impl PassKind {
    pub fn name(self) -> &'static str {
        match self {
            PassKind::Face => "face",
            PassKind::Probe => "probe",
            PassKind::Planar => "planar",
            PassKind::Distance => "distance",
            PassKind::Round => "round",
            PassKind::Main => "main",
            PassKind::March => "march",
            PassKind::Trace => "trace",
            PassKind::Prefilter => "prefilter",
        }
    }
}

/// An image (or part of one) that passes hand to each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Resource {
    /// The probe cubes of one slot (one cube-array view).
    Cubes(usize),
    /// The depth image every cube probe pass shares.
    ProbeDepth,
    /// Lookup "hybrid": the distance pyramids of every cube (one view).
    Distances,
    /// Rough mirrors: the filtered cubes of one slot.
    Prefiltered(usize),
    /// The planar probes' images of one slot.
    Planar(usize),
    /// The depth image the planar probes share.
    PlanarDepth,
    /// The main pass's colour.
    Main,
    /// Lookup "hybrid": the frame's list of mirror rays for the march pass.
    Marches,
    /// Lookup "hybrid": the frame's list of rays for the trace pass.
    Rays,
}

/// How a pass touches a resource.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Access {
    /// Written as a render pass attachment (colour or depth).
    Attachment,
    /// Sampled by fragment shaders.
    Fragment,
    ComputeRead,
    ComputeWrite,
    /// Read by a copy.
    Transfer,
    /// Written by a transfer (a buffer update).
    Clear,
    /// Written (appended to, atomically) by fragment shaders.
    FragmentWrite,
    /// Read as an indirect dispatch's group counts.
    Indirect,
}

impl Access {
    pub fn writes(self) -> bool {
        matches!(
            self,
            Access::Attachment | Access::ComputeWrite | Access::Clear | Access::FragmentWrite
        )
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Use {
    pub resource: Resource,
    pub access: Access,
}

/// Who last touched a resource before a pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Earlier {
    /// Pass `n` of this list.
    Pass(usize),
    /// The frames submitted before this one, which may have touched it in
    /// every way this resource is touched.
    Frames,
}

/// Pass `to` must wait for `from`'s `from_access` of `resource`: a
/// read-after-write, write-after-read or write-after-write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Dependency {
    pub resource: Resource,
    pub from: Earlier,
    pub from_access: Access,
    pub to_access: Access,
}

/// What a pass records.
#[derive(Debug, Clone, PartialEq)]
pub enum Op {
    /// Probe render `render` (its draw calls): faces `faces` of `cube` at mip
    /// `level` in one render pass, the face views from `first_view`; with
    /// per-face rendering one face, `face`.
    Probe {
        render: usize,
        probe: usize,
        cube: usize,
        faces: u8,
        face: Option<CubeFace>,
        level: u32,
        first_view: u32,
        read_slot: Option<usize>,
    },
    /// Planar probe render `render`: into `layer` of the planar images, from
    /// view `view`, only the `footprint` texels when given. `mirrored_twice`:
    /// its camera is a reflection of a reflection (front faces wind back).
    Planar {
        render: usize,
        probe: usize,
        layer: usize,
        view: u32,
        footprint: Option<[u32; 4]>,
        mirrored_twice: bool,
        read_slot: Option<usize>,
    },
    /// Lookup "hybrid": the probe depth of faces `faces` into the distances
    /// of `cube` at `level` (per-face: the depth image holds one face).
    Distance {
        cube: usize,
        faces: u8,
        level: u32,
        depth: DepthRange,
        one_face_depth: bool,
    },
    /// The distance pyramid's levels above `level` for `cube`.
    Pyramid { cube: usize, level: u32 },
    /// The roughness bands of `cube` (slot, probe), just rendered.
    Prefilter { slot: usize, probe: usize },
    /// The main view, sampling the probes of `read_slot`; `copy`: the
    /// read-back copy follows it (no trace pass does).
    Main { read_slot: Option<usize>, copy: bool },
    /// Lookup "hybrid": the main pass's march list marched into its colour
    /// with the probes of `read_slot` (the rays they cannot answer listed for
    /// the trace pass).
    March { read_slot: Option<usize> },
    /// Lookup "hybrid": the ray list traced into the main colour, then the
    /// read-back copy.
    Trace,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Pass {
    /// The profile's and the debug label's name ("probe ball round 1 face +X").
    pub name: String,
    pub op: Op,
    pub uses: Vec<Use>,
    /// What must be done before this pass starts (sorted, no repeats).
    pub after: Vec<Dependency>,
    /// Timed: a timestamp follows the pass and the profile shows it so.
    pub timed: Option<PassKind>,
}

/// A bounce round's passes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RoundPasses {
    pub number: u32,
    pub passes: Range<usize>,
}

/// What the list needs besides the plan.
#[derive(Debug, Clone)]
pub struct PassOptions<'a> {
    pub strategy: Strategy,
    /// Lookup "hybrid": probes keep distance pyramids.
    pub hybrid: bool,
    /// Per scene object: a rough mirror, whose probe is prefiltered after
    /// every render.
    pub rough: &'a [bool],
    /// Per probe (plan order), its reflector's name.
    pub names: &'a [String],
    /// Lookup "hybrid" with a march pass and a trace pass after the main
    /// pass.
    pub trace_pass: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct PassList {
    /// Every round's passes, then the main pass and (lookup "hybrid") the
    /// march and trace passes.
    pub passes: Vec<Pass>,
    pub rounds: Vec<RoundPasses>,
}

impl PassList {
    pub fn build(plan: &FramePlan, layout: &ProbeLayout, options: &PassOptions<'_>) -> PassList {
        let planar_count = plan.planar_count();
        let mut b = Builder {
            plan,
            layout,
            planar_layout: ProbeLayout::new(planar_count, layout.slots),
            options,
            prefiltered: plan.probes.iter().any(|p| options.rough[p.reflector]),
            passes: Vec::new(),
        };
        let mut rounds = Vec::new();
        let mut render = 0;
        for round in &plan.rounds {
            let first = b.passes.len();
            for pr in &round.renders {
                b.probe_render(round, pr, render);
                render += 1;
            }
            rounds.push(RoundPasses {
                number: round.number,
                passes: first..b.passes.len(),
            });
        }
        let mut uses = b.sampled(plan.main_read_slot);
        uses.push(Use::new(Resource::Main, Access::Attachment));
        let trace = options.trace_pass;
        if trace {
            // Past a full march list a fragment marches in place and lists
            // its ray for the trace pass itself.
            for list in [Resource::Marches, Resource::Rays] {
                uses.push(Use::new(list, Access::Clear));
                uses.push(Use::new(list, Access::FragmentWrite));
            }
        } else {
            uses.push(Use::new(Resource::Main, Access::Transfer));
        }
        let op = Op::Main {
            read_slot: plan.main_read_slot,
            copy: !trace,
        };
        b.passes.push(Pass::new("main".into(), op, uses, Some(PassKind::Main)));
        if trace {
            // The march reads the distances and the cubes, as the main pass
            // would have.
            let mut uses: Vec<Use> = b
                .sampled(plan.main_read_slot)
                .into_iter()
                .filter(|u| matches!(u.resource, Resource::Distances | Resource::Cubes(_)))
                .map(|u| Use::new(u.resource, Access::ComputeRead))
                .collect();
            uses.extend([
                Use::new(Resource::Marches, Access::ComputeRead),
                Use::new(Resource::Marches, Access::Indirect),
                Use::new(Resource::Main, Access::ComputeRead),
                Use::new(Resource::Main, Access::ComputeWrite),
                Use::new(Resource::Rays, Access::ComputeRead),
                Use::new(Resource::Rays, Access::ComputeWrite),
            ]);
            let op = Op::March {
                read_slot: plan.main_read_slot,
            };
            b.passes
                .push(Pass::new("march".into(), op, uses, Some(PassKind::March)));
            let uses = vec![
                Use::new(Resource::Rays, Access::ComputeRead),
                Use::new(Resource::Rays, Access::Indirect),
                Use::new(Resource::Main, Access::ComputeRead),
                Use::new(Resource::Main, Access::ComputeWrite),
                Use::new(Resource::Main, Access::Transfer),
            ];
            b.passes
                .push(Pass::new("trace".into(), Op::Trace, uses, Some(PassKind::Trace)));
        }
        let mut passes = b.passes;
        derive_dependencies(&mut passes);
        PassList { passes, rounds }
    }

    /// The main pass.
    pub fn main(&self) -> &Pass {
        self.passes
            .iter()
            .find(|p| matches!(p.op, Op::Main { .. }))
            .expect("every list has a main pass")
    }

    /// The passes after the last round: the main pass, and the march and
    /// trace passes where there are.
    pub fn after_rounds(&self) -> &[Pass] {
        let end = self.rounds.last().map_or(0, |r| r.passes.end);
        &self.passes[end..]
    }

    /// Round `k`'s passes (0-based).
    pub fn round(&self, k: usize) -> &[Pass] {
        &self.passes[self.rounds[k].passes.clone()]
    }

    /// The timestamps recording this list writes in `submissions`
    /// submissions: one at the start of each, one after each timed pass and
    /// one after each round. The pool is sized from this; nothing else counts.
    pub fn stamp_count(&self, submissions: usize) -> u32 {
        let timed = self.passes.iter().filter(|p| p.timed.is_some()).count();
        (submissions + timed + self.rounds.len()) as u32
    }
}

/// The list as it is built, round by round.
struct Builder<'a> {
    plan: &'a FramePlan,
    layout: &'a ProbeLayout,
    planar_layout: ProbeLayout,
    options: &'a PassOptions<'a>,
    /// Some probe is prefiltered: the filtered cubes are bound.
    prefiltered: bool,
    passes: Vec<Pass>,
}

impl Builder<'_> {
    /// What a view pass sampling the probes of `slot` reads: that slot's
    /// images, and with lookup "hybrid" the distances of every slot (one
    /// view, bound even where no probe is sampled).
    fn sampled(&self, slot: Option<usize>) -> Vec<Use> {
        let mut uses: Vec<Resource> = self.options.hybrid.then_some(Resource::Distances).into_iter().collect();
        if let Some(s) = slot {
            uses.push(Resource::Cubes(s));
            uses.extend((self.planar_layout.probes > 0).then_some(Resource::Planar(s)));
            uses.extend(self.prefiltered.then_some(Resource::Prefiltered(s)));
        }
        uses.into_iter()
            .map(|resource| Use::new(resource, Access::Fragment))
            .collect()
    }

    /// The passes of probe render `render` (`pr`, in `round`).
    fn probe_render(&mut self, round: &Round, pr: &ProbeRender, render: usize) {
        let probe = &self.plan.probes[pr.probe];
        let label = format!("probe {} round {}", self.options.names[pr.probe], round.number);
        if probe.planar.is_some() {
            self.planar(round, pr, render, label);
            return;
        }
        self.cube(round, pr, render, &label);
        if self.options.rough[probe.reflector] {
            self.prefilter(round, pr.probe);
        }
    }

    /// A planar probe's pass.
    fn planar(&mut self, round: &Round, pr: &ProbeRender, render: usize, label: String) {
        let Some(p) = &self.plan.probes[pr.probe].planar else {
            return;
        };
        {
            let mut uses = self.sampled(round.read_slot);
            uses.push(Use::new(Resource::Planar(round.write_slot), Access::Attachment));
            uses.push(Use::new(Resource::PlanarDepth, Access::Attachment));
            let op = Op::Planar {
                render,
                probe: pr.probe,
                layer: self.planar_layout.index(round.write_slot, p.index),
                view: planar_view(p.index),
                footprint: p.footprint,
                mirrored_twice: p.camera.view.determinant() > 0.0,
                read_slot: round.read_slot,
            };
            self.passes
                .push(Pass::new(format!("{label} (planar)"), op, uses, Some(PassKind::Planar)));
        }
    }

    /// A cube probe's render passes (six with per-face rendering, else one)
    /// and, lookup "hybrid", the conversion of their depth to distances and
    /// the distance pyramid.
    fn cube(&mut self, round: &Round, pr: &ProbeRender, render: usize, label: &str) {
        let probe = &self.plan.probes[pr.probe];
        let cube = self.layout.index(round.write_slot, pr.probe);
        let first_view = first_face_view(self.planar_layout.probes, render);
        let probe_pass = |b: &Self, faces: u8, face: Option<CubeFace>, name: String, kind| {
            let mut uses = b.sampled(round.read_slot);
            uses.push(Use::new(Resource::Cubes(round.write_slot), Access::Attachment));
            uses.push(Use::new(Resource::ProbeDepth, Access::Attachment));
            let op = Op::Probe {
                render,
                probe: pr.probe,
                cube,
                faces,
                face,
                level: probe.level,
                first_view,
                read_slot: round.read_slot,
            };
            Pass::new(name, op, uses, Some(kind))
        };
        let hybrid = self.options.hybrid;
        let distance = |faces: u8, name: String, one_face_depth| {
            let uses = vec![
                Use::new(Resource::ProbeDepth, Access::ComputeRead),
                Use::new(Resource::Distances, Access::ComputeWrite),
            ];
            let op = Op::Distance {
                cube,
                faces,
                level: probe.level,
                depth: probe.depth,
                one_face_depth,
            };
            Pass::new(name, op, uses, Some(PassKind::Distance))
        };
        match self.options.strategy {
            // Faces nothing samples are not rendered: they keep what they hold.
            Strategy::PerFace => {
                for face in CubeFace::ALL.into_iter().filter(|f| pr.faces & f.bit() != 0) {
                    let face_label = format!("{label} face {}", face.label());
                    let pass = probe_pass(self, face.bit(), Some(face), face_label.clone(), PassKind::Face);
                    self.passes.push(pass);
                    if hybrid {
                        // The next face's pass reuses the depth image.
                        self.passes
                            .push(distance(face.bit(), format!("{face_label} distances"), true));
                    }
                }
            }
            Strategy::Multiview | Strategy::Layered => {
                let how = if self.options.strategy == Strategy::Multiview {
                    "multiview"
                } else {
                    "layered"
                };
                let pass = probe_pass(self, pr.faces, None, format!("{label} ({how})"), PassKind::Probe);
                self.passes.push(pass);
                if hybrid {
                    self.passes
                        .push(distance(pr.faces, format!("{label} distances"), false));
                }
            }
        }
        if hybrid {
            // The levels above, once every face of the render is converted.
            let uses = vec![
                Use::new(Resource::Distances, Access::ComputeRead),
                Use::new(Resource::Distances, Access::ComputeWrite),
            ];
            let op = Op::Pyramid {
                cube,
                level: probe.level,
            };
            let name = format!("{label} distance pyramid");
            self.passes.push(Pass::new(name, op, uses, Some(PassKind::Distance)));
        }
    }

    /// A rough mirror's filter, after its probe's render in `round`. Its
    /// views span every slot: it samples every slot's cubes and reads and
    /// writes every slot's levels.
    fn prefilter(&mut self, round: &Round, probe: usize) {
        let uses: Vec<Use> = (0..self.layout.slots)
            .flat_map(|s| {
                [
                    Use::new(Resource::Cubes(s), Access::ComputeRead),
                    Use::new(Resource::Prefiltered(s), Access::ComputeRead),
                    Use::new(Resource::Prefiltered(s), Access::ComputeWrite),
                ]
            })
            .collect();
        let name = format!("prefilter {} round {}", self.options.names[probe], round.number);
        let op = Op::Prefilter {
            slot: round.write_slot,
            probe,
        };
        self.passes.push(Pass::new(name, op, uses, Some(PassKind::Prefilter)));
    }
}

impl Use {
    pub fn new(resource: Resource, access: Access) -> Use {
        Use { resource, access }
    }
}

impl Pass {
    fn new(name: String, op: Op, uses: Vec<Use>, timed: Option<PassKind>) -> Pass {
        Pass {
            name,
            op,
            uses,
            after: Vec::new(),
            timed,
        }
    }

    pub fn reads(&self, resource: Resource) -> bool {
        self.uses.iter().any(|u| u.resource == resource && !u.access.writes())
    }

    pub fn writes(&self, resource: Resource) -> bool {
        self.uses.iter().any(|u| u.resource == resource && u.access.writes())
    }
}

/// Every way the frames before this one may have touched `resource`
/// (`trace_pass`: theirs had one too).
fn earlier_frames(resource: Resource, trace_pass: bool) -> (Access, Vec<Access>) {
    match resource {
        Resource::Distances | Resource::Prefiltered(_) => {
            (Access::ComputeWrite, vec![Access::Fragment, Access::ComputeRead])
        }
        Resource::Cubes(_) => (Access::Attachment, vec![Access::Fragment, Access::ComputeRead]),
        Resource::ProbeDepth => (Access::Attachment, vec![Access::ComputeRead]),
        Resource::Planar(_) => (Access::Attachment, vec![Access::Fragment]),
        Resource::PlanarDepth => (Access::Attachment, Vec::new()),
        // The trace pass writes the main colour last; the viewer samples it,
        // the read-back copies it.
        Resource::Main if trace_pass => (
            Access::ComputeWrite,
            vec![Access::Fragment, Access::Transfer, Access::ComputeRead],
        ),
        Resource::Main => (Access::Attachment, vec![Access::Fragment, Access::Transfer]),
        Resource::Marches => (Access::FragmentWrite, vec![Access::ComputeRead, Access::Indirect]),
        // The march pass appends to it last.
        Resource::Rays => (Access::ComputeWrite, vec![Access::ComputeRead, Access::Indirect]),
    }
}

/// Fills each pass's `after`: a read waits for the last write of what it
/// reads; a write waits for the last write and for every read since. A
/// pass's own uses of one resource are ordered inside the pass.
fn derive_dependencies(passes: &mut [Pass]) {
    use std::collections::BTreeMap;
    let trace_pass = passes.iter().any(|p| p.op == Op::Trace);
    // Per resource: the last write, and the reads since.
    type Touch = (Earlier, Access);
    let mut state: BTreeMap<Resource, (Touch, Vec<Touch>)> = BTreeMap::new();
    for (i, pass) in passes.iter_mut().enumerate() {
        let mut after = Vec::new();
        for u in &pass.uses {
            let (write, reads) = state.entry(u.resource).or_insert_with(|| {
                let (w, r) = earlier_frames(u.resource, trace_pass);
                (
                    (Earlier::Frames, w),
                    r.into_iter().map(|a| (Earlier::Frames, a)).collect(),
                )
            });
            let from = if u.access.writes() {
                reads.iter().chain([&*write]).copied().collect::<Vec<_>>()
            } else {
                vec![*write]
            };
            for (from, from_access) in from.into_iter().filter(|(f, _)| *f != Earlier::Pass(i)) {
                after.push(Dependency {
                    resource: u.resource,
                    from,
                    from_access,
                    to_access: u.access,
                });
            }
        }
        for u in &pass.uses {
            let (write, reads) = state.get_mut(&u.resource).expect("entered above");
            if u.access.writes() {
                *write = (Earlier::Pass(i), u.access);
                reads.clear();
            } else if !reads.contains(&(Earlier::Pass(i), u.access)) {
                reads.push((Earlier::Pass(i), u.access));
            }
        }
        after.sort();
        after.dedup();
        pass.after = after;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu_scene::camera::ALL_FACES;
    use crate::render::plan::PlanOptions;
    use crate::scene::{RenderOverrides, Scene};
    use std::path::Path;

    /// The plan that skips nothing, and the list of its passes.
    fn list(text: &str, strategy: Strategy, hybrid: bool) -> (FramePlan, PassList) {
        list_with(text, strategy, hybrid, false)
    }

    /// As `list`, with a trace pass after the main pass or not.
    fn list_with(text: &str, strategy: Strategy, hybrid: bool, trace_pass: bool) -> (FramePlan, PassList) {
        let scene = Scene::parse(Path::new("passes.toml"), text, &RenderOverrides::default()).unwrap();
        let everything = PlanOptions {
            no_skip: true,
            history: None,
            frame: 0,
        };
        let plan = FramePlan::with_options(&scene, &everything);
        let rough: Vec<bool> = scene.objects.iter().map(|o| o.material.roughness > 0.0).collect();
        let names: Vec<String> = plan
            .probes
            .iter()
            .map(|p| scene.objects[p.reflector].name.clone())
            .collect();
        let layout = ProbeLayout::new(plan.probes.len(), plan.slot_count());
        let options = PassOptions {
            strategy,
            hybrid,
            rough: &rough,
            names: &names,
            trace_pass,
        };
        let list = PassList::build(&plan, &layout, &options);
        (plan, list)
    }

    fn uses(pass: &Pass) -> Vec<(Resource, Access)> {
        let mut u: Vec<_> = pass.uses.iter().map(|u| (u.resource, u.access)).collect();
        u.sort();
        u
    }

    fn dep(resource: Resource, from: usize, from_access: Access, to_access: Access) -> Dependency {
        Dependency {
            resource,
            from: Earlier::Pass(from),
            from_access,
            to_access,
        }
    }

    const CAMERA: &str = "[camera]\neye = [0.0, 1.0, 6.0]\ntarget = [0.0, 0.0, 0.0]\n";

    #[test]
    fn a_per_face_hybrid_frame_converts_each_face_before_the_next_and_builds_the_pyramid_last() {
        let text = format!(
            "{CAMERA}[render]\nbounces = 1\n\
             [[object]]\nname = \"ball\"\nmesh = \"sphere\"\nmaterial = {{ kind = \"mirror\" }}\n\
             [[object]]\nmesh = \"cube\"\ntranslate = [2.0, 0.0, 0.0]\nmaterial = {{ kind = \"lambert\" }}\n"
        );
        let (plan, list) = list(&text, Strategy::PerFace, true);
        assert_eq!((plan.probes.len(), plan.rounds.len()), (1, 1));
        // Six faces, each a pass and its conversion, then the pyramid; then main.
        let faces = 6;
        assert_eq!(list.passes.len(), 2 * faces + 1 + 1);
        assert_eq!(
            list.rounds,
            vec![RoundPasses {
                number: 1,
                passes: 0..2 * faces + 1
            }]
        );
        for (f, face) in CubeFace::ALL.into_iter().enumerate() {
            let (pass, convert) = (&list.passes[2 * f], &list.passes[2 * f + 1]);
            assert_eq!(pass.name, format!("probe ball round 1 face {}", face.label()));
            assert!(
                matches!(pass.op, Op::Probe { face: Some(g), faces, cube: 0, .. } if g == face && faces == face.bit())
            );
            // Round 1 samples no probe; the distances view is bound all the same.
            assert_eq!(
                uses(pass),
                vec![
                    (Resource::Cubes(0), Access::Attachment),
                    (Resource::ProbeDepth, Access::Attachment),
                    (Resource::Distances, Access::Fragment),
                ]
            );
            assert_eq!(
                uses(convert),
                vec![
                    (Resource::ProbeDepth, Access::ComputeRead),
                    (Resource::Distances, Access::ComputeWrite),
                ]
            );
            assert!(matches!(convert.op, Op::Distance { faces, one_face_depth: true, .. } if faces == face.bit()));
            // The conversion waits for its face's depth; the next face for the
            // conversion's distances and for its reading the depth.
            assert!(convert.after.contains(&dep(
                Resource::ProbeDepth,
                2 * f,
                Access::Attachment,
                Access::ComputeRead
            )));
            // ... and for its face's pass to finish sampling the distances it overwrites.
            assert!(convert
                .after
                .contains(&dep(Resource::Distances, 2 * f, Access::Fragment, Access::ComputeWrite)));
            if f > 0 {
                let before = 2 * f - 1;
                assert!(pass.after.contains(&dep(
                    Resource::Distances,
                    before,
                    Access::ComputeWrite,
                    Access::Fragment
                )));
                assert!(pass.after.contains(&dep(
                    Resource::ProbeDepth,
                    before,
                    Access::ComputeRead,
                    Access::Attachment
                )));
            }
        }
        // The first face and conversion wait for the frames before: their
        // reads and writes of the distances (the last pyramid, the main pass).
        let frames = |resource, from_access, to_access| Dependency {
            resource,
            from: Earlier::Frames,
            from_access,
            to_access,
        };
        let distances = Resource::Distances;
        assert!(list.passes[0]
            .after
            .contains(&frames(distances, Access::ComputeWrite, Access::Fragment)));
        for (from, to) in [
            (Access::ComputeRead, Access::ComputeWrite),
            (Access::ComputeWrite, Access::ComputeWrite),
        ] {
            assert!(list.passes[1].after.contains(&frames(distances, from, to)));
        }
        let pyramid = &list.passes[2 * faces];
        assert!(matches!(pyramid.op, Op::Pyramid { cube: 0, level: 0 }));
        let last_convert = 2 * faces - 1;
        assert!(pyramid.after.contains(&dep(
            Resource::Distances,
            last_convert,
            Access::ComputeWrite,
            Access::ComputeRead
        )));
        let main = list.main();
        assert_eq!(
            main.op,
            Op::Main {
                read_slot: Some(0),
                copy: true
            }
        );
        assert!(main.after.contains(&dep(
            Resource::Distances,
            2 * faces,
            Access::ComputeWrite,
            Access::Fragment
        )));
        // The last face (-Z) wrote the cube the main pass samples.
        assert!(main.after.contains(&dep(
            Resource::Cubes(0),
            2 * faces - 2,
            Access::Attachment,
            Access::Fragment
        )));
        // Every pass is timed: one stamp at the start, one after each pass, one after the round.
        assert!(list.passes.iter().all(|p| p.timed.is_some()));
        assert_eq!(list.stamp_count(1), (1 + (2 * faces + 2) + 1) as u32);
    }

    #[test]
    fn the_march_and_trace_passes_follow_the_main_pass_and_wait_for_its_lists_and_colour() {
        let text =
            format!("{CAMERA}[[object]]\nname = \"ball\"\nmesh = \"sphere\"\nmaterial = {{ kind = \"mirror\" }}\n");
        let (_, without) = list_with(&text, Strategy::Multiview, true, false);
        let (_, list) = list_with(&text, Strategy::Multiview, true, true);
        let n = list.passes.len();
        assert_eq!(n, without.passes.len() + 2);
        let (main, march, trace) = (&list.passes[n - 3], &list.passes[n - 2], &list.passes[n - 1]);
        assert_eq!(list.main(), main);
        assert_eq!(list.after_rounds(), &list.passes[n - 3..]);
        assert_eq!(without.after_rounds(), std::slice::from_ref(without.main()));
        // The main pass empties and fills both lists; the trace pass copies.
        assert!(matches!(main.op, Op::Main { copy: false, .. }));
        assert!(matches!(without.main().op, Op::Main { copy: true, .. }));
        assert_eq!(march.timed, Some(PassKind::March));
        assert_eq!((trace.op.clone(), trace.timed), (Op::Trace, Some(PassKind::Trace)));
        let main_uses = uses(main);
        for list in [Resource::Marches, Resource::Rays] {
            assert!(main_uses.contains(&(list, Access::Clear)));
            assert!(main_uses.contains(&(list, Access::FragmentWrite)));
        }
        assert!(!main_uses.contains(&(Resource::Main, Access::Transfer)));
        // The march reads what the main pass would have sampled, its list,
        // and the colour it writes; it appends to the ray list.
        let read_slot = match main.op {
            Op::Main { read_slot, .. } => read_slot,
            _ => unreachable!(),
        };
        assert_eq!(march.op, Op::March { read_slot });
        let cubes = Resource::Cubes(read_slot.expect("the main pass samples a slot"));
        assert_eq!(
            uses(march),
            vec![
                (cubes, Access::ComputeRead),
                (Resource::Distances, Access::ComputeRead),
                (Resource::Main, Access::ComputeRead),
                (Resource::Main, Access::ComputeWrite),
                (Resource::Marches, Access::ComputeRead),
                (Resource::Marches, Access::Indirect),
                (Resource::Rays, Access::ComputeRead),
                (Resource::Rays, Access::ComputeWrite),
            ]
        );
        assert_eq!(
            uses(trace),
            vec![
                (Resource::Main, Access::ComputeRead),
                (Resource::Main, Access::ComputeWrite),
                (Resource::Main, Access::Transfer),
                (Resource::Rays, Access::ComputeRead),
                (Resource::Rays, Access::Indirect),
            ]
        );
        // The march pass reads the mirror rays (and their group count) the
        // main pass appended, the colour it drew, and appends after the main
        // pass's appends to the ray list.
        let (m, k) = (n - 3, n - 2);
        for to in [Access::ComputeRead, Access::Indirect] {
            assert!(march
                .after
                .contains(&dep(Resource::Marches, m, Access::FragmentWrite, to)));
        }
        for to in [Access::ComputeRead, Access::ComputeWrite] {
            assert!(march.after.contains(&dep(Resource::Main, m, Access::Attachment, to)));
            assert!(march.after.contains(&dep(Resource::Rays, m, Access::FragmentWrite, to)));
        }
        // The trace pass reads the rays (and their group count) the march
        // pass appended, and the colour it wrote.
        for to in [Access::ComputeRead, Access::Indirect] {
            assert!(trace.after.contains(&dep(Resource::Rays, k, Access::ComputeWrite, to)));
        }
        for to in [Access::ComputeRead, Access::ComputeWrite, Access::Transfer] {
            assert!(trace.after.contains(&dep(Resource::Main, k, Access::ComputeWrite, to)));
        }
        // The main pass empties the lists only after the frames before read
        // them, and draws only after their trace pass wrote the colour.
        let earlier = |resource, from_access, to_access| Dependency {
            resource,
            from: Earlier::Frames,
            from_access,
            to_access,
        };
        for from in [Access::FragmentWrite, Access::ComputeRead, Access::Indirect] {
            assert!(main.after.contains(&earlier(Resource::Marches, from, Access::Clear)));
        }
        for from in [Access::ComputeWrite, Access::ComputeRead, Access::Indirect] {
            assert!(main.after.contains(&earlier(Resource::Rays, from, Access::Clear)));
        }
        assert!(main
            .after
            .contains(&earlier(Resource::Main, Access::ComputeWrite, Access::Attachment)));
        assert!(!without
            .main()
            .after
            .iter()
            .any(|d| d.from_access == Access::ComputeWrite && d.resource == Resource::Main));
        // Two more stamps: the march and trace passes are timed.
        assert_eq!(list.stamp_count(2), without.stamp_count(2) + 2);
    }

    #[test]
    fn a_multiview_rough_frame_of_two_rounds_filters_each_probe_after_each_render() {
        let mirror = "material = { kind = \"mirror\", roughness = 0.4 }";
        let text = format!(
            "{CAMERA}[render]\nbounces = 2\ncube_size = 64\n\
             [[object]]\nname = \"a\"\nmesh = \"sphere\"\ntranslate = [-1.5, 0.0, 0.0]\n{mirror}\n\
             [[object]]\nname = \"b\"\nmesh = \"sphere\"\ntranslate = [1.5, 0.0, 0.0]\n{mirror}\n"
        );
        let (plan, list) = list(&text, Strategy::Multiview, false);
        let (probes, rounds) = (plan.probes.len(), plan.rounds.len());
        assert_eq!((probes, rounds), (2, 2), "two mirrors that see each other, two bounces");
        // Per round and probe: its pass and its filter; then main.
        assert_eq!(list.passes.len(), rounds * probes * 2 + 1);
        let names: Vec<&str> = list.passes.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "probe a round 1 (multiview)",
                "prefilter a round 1",
                "probe b round 1 (multiview)",
                "prefilter b round 1",
                "probe a round 2 (multiview)",
                "prefilter a round 2",
                "probe b round 2 (multiview)",
                "prefilter b round 2",
                "main",
            ]
        );
        assert!(matches!(
            list.passes[4].op,
            Op::Probe {
                faces: ALL_FACES,
                face: None,
                cube: 2,
                read_slot: Some(0),
                render: 2,
                first_view,
                ..
            } if first_view == first_face_view(0, 2)
        ));
        // Round 2 samples slot 0 (cubes and filtered levels) and writes slot 1.
        assert_eq!(
            uses(&list.passes[4]),
            vec![
                (Resource::Cubes(0), Access::Fragment),
                (Resource::Cubes(1), Access::Attachment),
                (Resource::ProbeDepth, Access::Attachment),
                (Resource::Prefiltered(0), Access::Fragment),
            ]
        );
        // The filter samples every slot's cubes and writes every slot's levels.
        let filter = &list.passes[1];
        assert_eq!(filter.op, Op::Prefilter { slot: 0, probe: 0 });
        // Each round filters the slot it wrote.
        assert_eq!(list.passes[3].op, Op::Prefilter { slot: 0, probe: 1 });
        assert_eq!(list.passes[5].op, Op::Prefilter { slot: 1, probe: 0 });
        assert_eq!(list.passes[7].op, Op::Prefilter { slot: 1, probe: 1 });
        for s in 0..2 {
            assert!(filter.reads(Resource::Cubes(s)) && filter.writes(Resource::Prefiltered(s)));
        }
        assert!(filter
            .after
            .contains(&dep(Resource::Cubes(0), 0, Access::Attachment, Access::ComputeRead)));
        // The second filter of a round writes after the first.
        let filter_b = &list.passes[3];
        assert!(filter_b.after.contains(&dep(
            Resource::Prefiltered(0),
            1,
            Access::ComputeWrite,
            Access::ComputeWrite
        )));
        // Round 2's first pass samples what round 1's last filter wrote, and
        // writes a cube that filter read.
        let second = &list.passes[4];
        assert!(second.after.contains(&dep(
            Resource::Prefiltered(0),
            3,
            Access::ComputeWrite,
            Access::Fragment
        )));
        assert!(second
            .after
            .contains(&dep(Resource::Cubes(1), 3, Access::ComputeRead, Access::Attachment)));
        assert_eq!(
            list.main().op,
            Op::Main {
                read_slot: Some(1),
                copy: true
            }
        );
        assert!(list.main().after.contains(&dep(
            Resource::Prefiltered(1),
            7,
            Access::ComputeWrite,
            Access::Fragment
        )));
        // Stamps: each submission's first, one a pass, one a round.
        let timed = rounds * probes * 2 + 1;
        assert_eq!(list.stamp_count(1), (1 + timed + rounds) as u32);
        assert_eq!(
            list.stamp_count(rounds + 1),
            (rounds + 1 + timed + rounds) as u32,
            "converge: a submission a round"
        );
    }

    #[test]
    fn a_planar_frame_renders_the_mirrors_image_before_the_main_pass_samples_it() {
        let text = format!(
            "{CAMERA}[render]\nbounces = 1\n\
             [[object]]\nname = \"floor\"\nmesh = \"plane\"\ntranslate = [0.0, -1.0, 0.0]\nscale = 4.0\nmaterial = {{ kind = \"mirror\" }}\n\
             [[object]]\nmesh = \"sphere\"\nmaterial = {{ kind = \"lambert\" }}\n"
        );
        let (plan, list) = list(&text, Strategy::PerFace, false);
        assert_eq!(plan.planar_count(), 1);
        assert_eq!(list.passes.len(), 2);
        let planar = &list.passes[0];
        assert_eq!(planar.name, "probe floor round 1 (planar)");
        assert!(matches!(
            planar.op,
            Op::Planar { layer: 0, view, mirrored_twice: false, read_slot: None, render: 0, .. } if view == planar_view(0)
        ));
        assert_eq!(
            uses(planar),
            vec![
                (Resource::Planar(0), Access::Attachment),
                (Resource::PlanarDepth, Access::Attachment)
            ]
        );
        assert_eq!(planar.timed, Some(PassKind::Planar));
        let main = list.main();
        assert!(main.reads(Resource::Planar(0)) && main.reads(Resource::Cubes(0)));
        assert!(main
            .after
            .contains(&dep(Resource::Planar(0), 0, Access::Attachment, Access::Fragment)));
        // Before anything of this frame, the frames before: the planar pass
        // waits for their reads of its image.
        assert!(planar.after.contains(&Dependency {
            resource: Resource::Planar(0),
            from: Earlier::Frames,
            from_access: Access::Fragment,
            to_access: Access::Attachment,
        }));
        assert_eq!(list.stamp_count(1), 1 + 2 + 1);
    }

    #[test]
    fn a_cube_probes_views_follow_the_planar_probes_views() {
        let text = format!(
            "{CAMERA}[render]\nbounces = 1\n\
             [[object]]\nname = \"ball\"\nmesh = \"sphere\"\nmaterial = {{ kind = \"mirror\" }}\n\
             [[object]]\nname = \"floor\"\nmesh = \"plane\"\ntranslate = [0.0, -1.0, 0.0]\nscale = 4.0\nmaterial = {{ kind = \"mirror\" }}\n"
        );
        let (plan, list) = list(&text, Strategy::Multiview, false);
        assert_eq!((plan.planar_count(), plan.probes.len()), (1, 2));
        let planar_views: Vec<u32> = list
            .passes
            .iter()
            .filter_map(|p| match p.op {
                Op::Planar { view, .. } => Some(view),
                _ => None,
            })
            .collect();
        let cube_views: Vec<(usize, u32)> = list
            .passes
            .iter()
            .filter_map(|p| match p.op {
                Op::Probe { render, first_view, .. } => Some((render, first_view)),
                _ => None,
            })
            .collect();
        assert_eq!(planar_views, vec![planar_view(0)]);
        assert_eq!(cube_views.len(), 1);
        // The cube's six views come after the planar probe's one, never on it.
        let (render, first) = cube_views[0];
        // The ball is render 0: its views would start on the planar view if
        // the planar probes' were not counted before it.
        assert_eq!(render, 0, "the ball is render 0, the floor render 1");
        assert!(
            first > planar_view(0),
            "cube views {first}.. overlap the planar view {}",
            planar_view(0)
        );
    }
}
