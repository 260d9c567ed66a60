//! What this device can do for a scene, decided before anything is allocated:
//! the probe strategy (with a fallback for a defaulted one) and the sizes,
//! counts and memory the scene asks for.

use super::frame::layout::ProbeLayout;
use super::gpu::main_pass::MAIN_FORMAT;
use super::gpu::probe::{self, DEPTH_FORMAT, PROBE_FORMAT};
use super::plan::self_trace::traces_itself;
use super::plan::FramePlan;
use crate::error::{Error, Result};
use crate::gpu_scene::bindings::{MAX_LIGHTS, MAX_TEXTURES};
use crate::gpu_scene::camera::level_size;
use crate::scene::{Lookup, RenderSettings, Scene, Strategy};
use crate::vk::image::texel_bytes;
use crate::vk::DeviceInfo;

/// Why `info`'s device cannot render probes with `strategy`, if it cannot.
pub fn strategy_unsupported(info: &DeviceInfo, strategy: Strategy) -> Option<String> {
    match strategy {
        Strategy::PerFace => None,
        Strategy::Multiview if !info.multiview => Some(format!(
            "{} has no multiview (Vulkan 1.1 feature); use --strategy per-face or layered",
            info.name
        )),
        Strategy::Multiview if info.max_multiview_view_count < 6 => Some(format!(
            "{} renders at most {} views in a multiview pass, a cube needs 6; use --strategy per-face or layered",
            info.name, info.max_multiview_view_count
        )),
        Strategy::Multiview if info.quirks().broken_multiview => Some(format!(
            "{} ({}) puts every view of a multiview pass in layer 0 (a lavapipe bug before Mesa 25); \
             use --strategy layered or per-face, or install Mesa 25 from bookworm-backports (scripts/setup.sh)",
            info.name, info.driver_info
        )),
        Strategy::Layered if !info.shader_output_layer => Some(format!(
            "{} cannot write gl_Layer from a vertex shader (shaderOutputLayer); use --strategy per-face or multiview",
            info.name
        )),
        Strategy::Layered if info.max_framebuffer_layers < 6 => Some(format!(
            "{} allows {} framebuffer layers, a cube needs 6",
            info.name, info.max_framebuffer_layers
        )),
        _ => None,
    }
}

/// The strategy asked for; a defaulted one that this device cannot do falls
/// back to one it can (a chosen one is refused with the reason by check_limits).
pub fn choose_strategy(info: &DeviceInfo, render: &RenderSettings) -> Strategy {
    let asked = render.strategy;
    match strategy_unsupported(info, asked) {
        Some(why) if !render.origin.strategy_chosen => {
            let other = [Strategy::Layered, Strategy::PerFace]
                .into_iter()
                .find(|s| strategy_unsupported(info, *s).is_none())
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

fn gib(bytes: u64) -> String {
    format!("{:.2} GiB", bytes as f64 / (1u64 << 30) as f64)
}

/// Bytes of the render targets: (probes, their distance pyramids and the
/// planar probes' images; the main image).
pub fn target_bytes(scene: &Scene, plan: &FramePlan, strategy: Strategy, frames_in_flight: u32) -> (u64, u64) {
    let r = &scene.render;
    let cube = r.cube_size as u64 * r.cube_size as u64;
    // Texels of a face over its mip levels (`cube_size = "auto"` has several).
    let face: u64 = (0..super::plan::sizing::probe_levels(r))
        .map(|l| (level_size(r.cube_size, l) as u64).pow(2))
        .sum();
    let cubes = plan.probes.len() as u64 * plan.slot_count() as u64;
    let probes = if plan.probes.is_empty() {
        0
    } else {
        cubes * face * 6 * texel_bytes(PROBE_FORMAT)
            + cube * probe::depth_layers(strategy) as u64 * texel_bytes(DEPTH_FORMAT)
    };
    // Lookup "hybrid": R32F min and max pyramids of every face, full mip chains.
    let pyramids = if r.lookup == Lookup::Hybrid && !plan.probes.is_empty() {
        let chain: u64 = (0..super::gpu::distance::full_levels(r.cube_size))
            .map(|l| (level_size(r.cube_size, l) as u64).pow(2))
            .sum();
        cubes * 6 * 2 * chain * 4
    } else {
        0
    };
    // Planar probes: an image per planar probe and slot, and one depth image.
    let planar_count = plan.planar_count() as u64;
    let (pw, ph) = plan.planar_extent;
    let planar = if planar_count > 0 {
        let texels = pw as u64 * ph as u64;
        texels * (planar_count * plan.slot_count() as u64 * texel_bytes(PROBE_FORMAT) + texel_bytes(DEPTH_FORMAT))
    } else {
        0
    };
    let probes = probes + pyramids + planar;
    let pixels = (r.width * r.ssaa) as u64 * (r.height * r.ssaa) as u64;
    // Colour and depth once, a host read-back copy per frame in flight.
    let main = pixels
        * (texel_bytes(MAIN_FORMAT) + texel_bytes(DEPTH_FORMAT) + texel_bytes(MAIN_FORMAT) * frames_in_flight as u64);
    (probes, main)
}

/// Refuses sizes this device cannot hold before anything is allocated.
pub fn check_limits(
    info: &DeviceInfo,
    scene: &Scene,
    plan: &FramePlan,
    strategy: Strategy,
    frames_in_flight: u32,
) -> Result<()> {
    check_sizes(info, scene, plan)?;
    check_layers(info, scene, plan)?;
    check_counts(info, scene)?;
    if let Some(why) = strategy_unsupported(info, strategy).filter(|_| !plan.rounds.is_empty()) {
        return Err(Error::BadInput(format!("strategy \"{}\": {why}", strategy.name())));
    }
    check_memory(info, scene, plan, strategy, frames_in_flight)
}

/// The largest image side the device can render into.
fn largest_side(info: &DeviceInfo) -> u32 {
    info.max_image_dimension_2d
        .min(info.max_framebuffer_width.min(info.max_framebuffer_height))
}

/// The probes' and the output's sides.
fn check_sizes(info: &DeviceInfo, scene: &Scene, plan: &FramePlan) -> Result<()> {
    let r = &scene.render;
    let framebuffer_side = info.max_framebuffer_width.min(info.max_framebuffer_height);
    // The cube size only matters when a probe is rendered.
    if !plan.probes.is_empty() && (r.cube_size > info.max_image_dimension_cube || r.cube_size > framebuffer_side) {
        return Err(Error::BadInput(format!(
            "{}: cube_size {} is above this device's limit {} (maxImageDimensionCube {}, maxFramebufferWidth/Height {}/{})",
            r.origin.cube_size,
            r.cube_size,
            info.max_image_dimension_cube.min(framebuffer_side),
            info.max_image_dimension_cube,
            info.max_framebuffer_width,
            info.max_framebuffer_height
        )));
    }
    if !plan.probes.is_empty() && r.lookup == Lookup::Hybrid && !r.cube_size.is_power_of_two() {
        return Err(Error::BadInput(format!(
            "{}: lookup \"hybrid\" needs a cube_size that is a power of two (its distance pyramids halve exactly), got {}",
            r.origin.cube_size, r.cube_size
        )));
    }
    let limit_2d = largest_side(info);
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
    Ok(())
}

/// The probes' and planar probes' array layers, and the planar images' side.
fn check_layers(info: &DeviceInfo, scene: &Scene, plan: &FramePlan) -> Result<()> {
    let (r, file) = (&scene.render, scene.path.display());
    let limit_2d = largest_side(info);
    if !plan.probes.is_empty() {
        if !info.image_cube_array {
            return Err(Error::NoDevice(format!(
                "{} has no cube-map arrays (imageCubeArray), where cubeflect keeps its probes",
                info.name
            )));
        }
        let layers = ProbeLayout::new(plan.probes.len(), plan.slot_count()).cube_layers();
        if layers > info.max_image_array_layers {
            return Err(Error::BadInput(format!(
                "{file}: {} mirrors need {layers} probe layers ({} slot(s) of 6 faces each); this device allows {} (maxImageArrayLayers)",
                plan.probes.len(),
                plan.slot_count(),
                info.max_image_array_layers
            )));
        }
    }
    let planar_count = plan.planar_count();
    if planar_count > 0 {
        let (pw, ph) = plan.planar_extent;
        if pw.max(ph) > limit_2d {
            return Err(Error::BadInput(format!(
                "{file}: planar probes of {pw}x{ph} (the output at ssaa {} times planar_scale {}) are above this device's largest image side {limit_2d}",
                r.ssaa, r.planar_scale
            )));
        }
        let layers = ProbeLayout::new(planar_count, plan.slot_count()).count() as u32;
        if layers > info.max_image_array_layers {
            return Err(Error::BadInput(format!(
                "{file}: {planar_count} flat mirrors need {layers} planar probe layers; this device allows {} (maxImageArrayLayers)",
                info.max_image_array_layers
            )));
        }
    }
    Ok(())
}

/// Textures, lights and the samplers a shader stage binds.
fn check_counts(info: &DeviceInfo, scene: &Scene) -> Result<()> {
    let file = scene.path.display();
    let counts = [
        (scene.textures.len(), MAX_TEXTURES, "textures are used"),
        (scene.lights.len(), MAX_LIGHTS, "lights are in the scene"),
    ];
    for (n, max, what) in counts {
        if n > max as usize {
            return Err(Error::BadInput(format!(
                "{file}: {n} {what}; at most {max} are supported"
            )));
        }
    }
    // Textures, the two environment samplers, the probes, their distances
    // and the planar probes.
    let samplers = MAX_TEXTURES + 5;
    if info.max_per_stage_descriptor_samplers < samplers {
        return Err(Error::NoDevice(format!(
            "{} allows {} samplers per shader stage; cubeflect needs {samplers}",
            info.name, info.max_per_stage_descriptor_samplers
        )));
    }
    Ok(())
}

/// Memory the render targets need, against the largest device-local heap:
/// half of it, to leave room for everything else the device holds.
fn check_memory(
    info: &DeviceInfo,
    scene: &Scene,
    plan: &FramePlan,
    strategy: Strategy,
    frames_in_flight: u32,
) -> Result<()> {
    let (r, file) = (&scene.render, scene.path.display());
    let (probes, main) = target_bytes(scene, plan, strategy, frames_in_flight);
    let heap = info.device_local_heap_bytes;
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

/// What this frame will leave out of the mirrors that can see themselves
/// (`Object::self_sight`): a probe never holds its own reflector, so a
/// mirror that does not trace itself first (`[object.probe] self = "off"`,
/// or a rough one: `plan::self_trace::traces_itself`) misses its
/// self-reflection.
/// Lookup "trace" traces the whole scene and misses nothing. One line per
/// such mirror, for the log.
pub fn self_reflections_left_out(scene: &Scene) -> Vec<String> {
    if scene.render.lookup == Lookup::Trace || scene.render.bounces == 0 {
        return Vec::new();
    }
    scene
        .objects
        .iter()
        .filter(|o| !traces_itself(scene, o))
        .filter_map(|o| match &o.self_sight {
            Some(crate::scene::SelfSight::MaySee(why)) => Some(format!(
                "{}: mirror \"{}\" can see itself ({}: {why}); lookup \"{}\" does not draw its self-reflection ({}; lookup \"trace\" does)",
                scene.path.display(),
                o.name,
                scene.meshes[o.mesh].source,
                scene.render.lookup.name(),
                if o.material.roughness > 0.0 {
                    "it is rough"
                } else if scene.render.no_self {
                    "--no-self"
                } else {
                    "[object.probe] self = \"off\""
                }
            )),
            _ => None,
        })
        .collect()
}

/// Refuses what rough mirrors cannot do yet: only cube probes of a fixed
/// size are prefiltered, and lookup "trace" traces perfect mirrors. (At
/// bounces 0 a rough mirror shows the environment prefiltered for its lobe,
/// env_prefiltered in glsl/include/shading.glsl.)
pub fn check_rough(scene: &Scene) -> Result<()> {
    for o in scene.objects.iter().filter(|o| o.material.roughness > 0.0) {
        check_rough_mirror(scene, o)?;
    }
    Ok(())
}

fn check_rough_mirror(scene: &Scene, o: &crate::scene::Object) -> Result<()> {
    let why = if !scene.render.cube_auto && super::gpu::prefilter::levels_for(scene.render.cube_size) < 2 {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn broken_lavapipe_multiview_is_refused_with_the_reason() {
        let old = DeviceInfo::lavapipe_for_tests("Mesa 22.3.6 (LLVM 15.0.6)");
        assert!(strategy_unsupported(&old, Strategy::Multiview)
            .unwrap()
            .contains("layer 0"));
        assert!(strategy_unsupported(&old, Strategy::Layered).is_none());
        let new = DeviceInfo::lavapipe_for_tests("Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6)");
        assert!(strategy_unsupported(&new, Strategy::Multiview).is_none());
    }

    #[test]
    fn strategies_a_device_cannot_do_say_why() {
        let mut d = DeviceInfo::lavapipe_for_tests("Mesa 25.0.7");
        assert!(Strategy::ALL.iter().all(|s| strategy_unsupported(&d, *s).is_none()));
        d.multiview = false;
        assert!(strategy_unsupported(&d, Strategy::Multiview)
            .unwrap()
            .contains("has no multiview"));
        assert!(strategy_unsupported(&d, Strategy::PerFace).is_none());
        d.multiview = true;
        d.max_multiview_view_count = 4;
        assert!(strategy_unsupported(&d, Strategy::Multiview)
            .unwrap()
            .contains("at most 4 views"));
        d.shader_output_layer = false;
        assert!(strategy_unsupported(&d, Strategy::Layered)
            .unwrap()
            .contains("shaderOutputLayer"));
    }

    #[test]
    fn a_concave_mirror_is_said_to_lose_its_self_reflection_only_where_it_does_not_trace_itself() {
        // Every shipped scene traces its concave mirrors (self = "auto"), so
        // none is warned of; with --no-self the torus and the corner are,
        // and no sphere, cube or flat mirror ever is.
        let scenes = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        let mut seen = Vec::new();
        for entry in std::fs::read_dir(&scenes).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "toml") {
                continue;
            }
            let scene = Scene::load(&path, &Default::default()).unwrap_or_else(|e| panic!("{e}"));
            let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
            assert_eq!(self_reflections_left_out(&scene), Vec::<String>::new(), "{stem}");
            let no_self = crate::scene::RenderOverrides {
                no_self: true,
                ..Default::default()
            };
            let lines = self_reflections_left_out(&Scene::load(&path, &no_self).unwrap());
            if lines.is_empty() {
                continue;
            }
            assert_eq!(lines.len(), 1, "{stem}: {lines:?}");
            assert!(
                lines[0].contains("can see itself") && lines[0].contains("concave") && lines[0].contains("--no-self"),
                "{}",
                lines[0]
            );
            seen.push(stem);
        }
        seen.sort();
        assert_eq!(seen, ["corner", "torus"]);
        // Lookup "trace" draws it, and bounces = 0 (environment mapping) has
        // no probe of the scene to leave it out of.
        let corner = scenes.join("corner.toml");
        for (lookup, bounces) in [("trace", 8), ("hybrid", 0)] {
            let o = crate::scene::RenderOverrides {
                lookup: Some(lookup.into()),
                bounces: Some(bounces),
                no_self: true,
                ..Default::default()
            };
            let scene = Scene::load(&corner, &o).unwrap();
            assert!(
                self_reflections_left_out(&scene).is_empty(),
                "{lookup}, {bounces} bounces"
            );
        }
    }
}
