//! Frame planning: what must be drawn this frame, decided on the CPU from the
//! scene alone (which probes, their cameras, which objects each face draws and
//! where each mirror's reflection comes from). The Vulkan passes only record it.

use super::camera::{CubeFace, DepthRange};
use crate::scene::Scene;
use glam::DVec3;

/// Where a mirror's reflected light comes from in one pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reflection {
    /// Not a mirror.
    None,
    /// The environment in the reflected direction (no bounce left).
    Environment,
    /// The cubemap of probe `n` (index into `FramePlan::probes`).
    Probe(usize),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Draw {
    /// Index into `Scene::objects`.
    pub object: usize,
    pub reflection: Reflection,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FacePlan {
    pub face: CubeFace,
    pub draws: Vec<Draw>,
}

/// One dynamic cubemap: a camera at the reflector's centre, six faces.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbePlan {
    /// Index into `Scene::objects` of the reflector that samples this probe.
    pub reflector: usize,
    /// Centre of the reflector's world bounds: the probe's camera position.
    pub centre: DVec3,
    pub depth: DepthRange,
    pub faces: Vec<FacePlan>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FramePlan {
    /// Probes rendered before the main pass, in order.
    pub probes: Vec<ProbePlan>,
    pub main_depth: DepthRange,
    pub main_draws: Vec<Draw>,
}

impl FramePlan {
    /// Plans a frame with `scene.render.bounces` (0 or 1): with 0 no probe is
    /// rendered and every mirror shows the environment; with 1 each reflector gets
    /// a probe that draws every other object, other mirrors showing the environment.
    pub fn new(scene: &Scene) -> FramePlan {
        let bounds = scene.bounds();
        let bounces = scene.render.bounces;
        let mut probes = Vec::new();
        let mut probe_of = vec![None; scene.objects.len()];
        if bounces >= 1 {
            for r in scene.reflectors() {
                let reflector = &scene.objects[r];
                let faces = CubeFace::ALL
                    .iter()
                    .map(|&face| FacePlan {
                        face,
                        draws: scene
                            .objects
                            .iter()
                            .enumerate()
                            // The reflector is never in its own probe: its camera sits inside it.
                            .filter(|(i, _)| *i != r)
                            .map(|(i, o)| Draw {
                                object: i,
                                reflection: if o.is_reflector() {
                                    Reflection::Environment
                                } else {
                                    Reflection::None
                                },
                            })
                            .collect(),
                    })
                    .collect();
                probe_of[r] = Some(probes.len());
                probes.push(ProbePlan {
                    reflector: r,
                    centre: reflector.bounds.center(),
                    depth: DepthRange::for_probe(&reflector.bounds, &bounds),
                    faces,
                });
            }
        }
        let main_draws = scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| Draw {
                object: i,
                reflection: match (o.is_reflector(), probe_of[i]) {
                    (false, _) => Reflection::None,
                    (true, Some(p)) => Reflection::Probe(p),
                    (true, None) => Reflection::Environment,
                },
            })
            .collect();
        FramePlan {
            probes,
            main_depth: DepthRange::for_camera(scene.camera.eye, &bounds),
            main_draws,
        }
    }

    /// Cube faces rendered this frame, over all probes.
    pub fn face_count(&self) -> usize {
        self.probes.iter().map(|p| p.faces.len()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{RenderOverrides, Scene};
    use std::path::Path;

    fn scene(text: &str, bounces: i64) -> Scene {
        let o = RenderOverrides {
            bounces: Some(bounces),
            ..Default::default()
        };
        Scene::parse(Path::new("plan.toml"), text, &o).unwrap()
    }

    const TWO_MIRRORS: &str = r#"
        [camera]
        eye = [0.0, 0.0, 8.0]
        target = [0.0, 0.0, 0.0]
        [[object]]
        name = "left"
        mesh = "sphere"
        translate = [-2.0, 0.0, 0.0]
        material = { kind = "mirror" }
        [[object]]
        name = "box"
        mesh = "cube"
        scale = 0.5
        material = { kind = "unlit", color = [1.0, 0.0, 0.0] }
        [[object]]
        name = "right"
        mesh = "sphere"
        translate = [2.0, 1.0, 0.0]
        material = { kind = "mirror" }
    "#;

    #[test]
    fn one_probe_per_reflector_without_itself() {
        let plan = FramePlan::new(&scene(TWO_MIRRORS, 1));
        assert_eq!(plan.probes.len(), 2);
        assert_eq!(plan.face_count(), 12);
        for probe in &plan.probes {
            assert_eq!(
                probe.faces.iter().map(|f| f.face).collect::<Vec<_>>(),
                CubeFace::ALL.to_vec(),
                "faces in Vulkan's layer order"
            );
            for face in &probe.faces {
                assert!(
                    face.draws.iter().all(|d| d.object != probe.reflector),
                    "reflector in its own probe"
                );
                assert_eq!(face.draws.len(), 2);
                for d in &face.draws {
                    let expected = if d.object == 1 {
                        Reflection::None
                    } else {
                        Reflection::Environment
                    };
                    assert_eq!(
                        d.reflection, expected,
                        "with one bounce another mirror shows the environment"
                    );
                }
            }
        }
        assert_eq!(plan.probes[1].centre, DVec3::new(2.0, 1.0, 0.0));
        assert_eq!(
            plan.main_draws.iter().map(|d| d.reflection).collect::<Vec<_>>(),
            vec![Reflection::Probe(0), Reflection::None, Reflection::Probe(1)]
        );
    }

    #[test]
    fn zero_bounces_renders_no_probe() {
        let plan = FramePlan::new(&scene(TWO_MIRRORS, 0));
        assert!(plan.probes.is_empty());
        assert_eq!(plan.main_draws[0].reflection, Reflection::Environment);
        assert_eq!(plan.main_draws[2].reflection, Reflection::Environment);
    }
}
