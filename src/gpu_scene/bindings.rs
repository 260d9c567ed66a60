// Descriptor sets, bindings, array sizes and enum values shared by the shaders
// and the host: the one place they are defined. build.rs `include!`s this file
// and hands every entry of SHADER_DEFINES to the GLSL compiler as a #define, so
// this file must stay free of `use` and crate paths.
//
// Set 0 is the scene as every renderer sees it (src/gpu_scene/, shaders'
// glsl/include/bindings.glsl); set 1 belongs to the technique using it: the
// rasterizer's draws and probes (src/render/, glsl/include/raster.glsl) or the
// reference's output (src/reference/, glsl/include/reference_main.glsl).

/// The scene: environment, views, materials, textures, and the BVH where a shader traces.
pub const SET_SCENE: u32 = 0;
/// The technique's own set.
pub const SET_TECHNIQUE: u32 = 1;
/// The march pass's third set: the trace pass's own (the main colour),
/// after the scene's and the rasterizer's.
pub const SET_MARCH_TARGET: u32 = 2;

/// Set 0, uniform buffer: environment kind, colour, SH irradiance, scene size.
pub const BINDING_FRAME: u32 = 0;
/// Set 0, storage buffer: one `View` per camera (the main camera first, then
/// whatever the technique adds, e.g. each probe face).
pub const BINDING_VIEWS: u32 = 1;
/// Set 0, storage buffer: one `Material` per scene object, in object order.
pub const BINDING_MATERIALS: u32 = 2;
/// Set 0, array of `MAX_TEXTURES` sampler2D: material textures.
pub const BINDING_TEXTURES: u32 = 3;
/// Set 0, samplerCube: the environment given as six faces.
pub const BINDING_ENV_CUBE: u32 = 4;
/// Set 0, sampler2D: the environment given as a lat-long image.
pub const BINDING_ENV_EQUIRECT: u32 = 5;
/// Set 0, where a shader traces rays (lookup "trace", the reference): storage
/// buffers of BVH nodes and triangles.
pub const BINDING_BVH_NODES: u32 = 6;
pub const BINDING_TRIANGLES: u32 = 7;
/// Set 0 of the rasterizer with lookup "hybrid", storage buffer: the rays
/// the probes could not answer (listed by the march pass, and by a main
/// pass fragment that marched in place), for the trace pass (a count,
/// the trace pass's indirect group counts, then one `Ray` each:
/// glsl/include/rays.glsl).
pub const BINDING_RAYS: u32 = 8;
/// Set 0 of the rasterizer with lookup "hybrid", storage buffer: the main
/// pass's mirror rays for the march pass (a count, the march pass's indirect
/// group counts, then one `MarchRay` each: glsl/include/rays.glsl).
pub const BINDING_MARCHES: u32 = 9;
/// The trace pass's own set (glsl/trace_rays.comp; the march pass's set 2):
/// the main pass's colour, a storage image each ray writes its pixel of.
pub const BINDING_TRACE_TARGET: u32 = 0;
/// Rays per workgroup of the trace pass and of the march pass.
pub const TRACE_LOCAL_SIZE: u32 = 64;
/// Entries of the BVH traversal stack (glsl/include/bvh.glsl); trees deeper
/// than it holds are refused when built (`Bvh::check_depth`).
pub const BVH_STACK: u32 = 64;

/// Set 1 of the rasterizer, storage buffer: one `Draw` per object per view origin.
pub const BINDING_DRAWS: u32 = 0;
/// Set 1 of the rasterizer, samplerCubeArray: the dynamic cubemaps of one slot.
pub const BINDING_PROBES: u32 = 1;
/// Set 1 of the rasterizer, sampler2DArray: the probes' distance pyramids
/// (lookup "hybrid"; every slot's, min layers then max layers).
pub const BINDING_DISTANCES: u32 = 2;
/// Set 1 of the rasterizer, sampler2DArray: the planar probes of one slot.
pub const BINDING_PLANAR: u32 = 3;
/// Rough mirrors: every probe cube of the slot, prefiltered for roughness
/// (mip l for roughness l / (levels - 1)), and the split-sum DFG table.
pub const BINDING_FILTERED: u32 = 4;
pub const BINDING_DFG: u32 = 5;
/// Set 1 of the rasterizer where a mirror traces itself (issue 21), storage
/// buffers: every self-tracing mesh's object-space BVH, nodes and
/// triangles (src/render/self_bvh.rs, glsl/include/self_trace.glsl).
pub const BINDING_SELF_NODES: u32 = 6;
pub const BINDING_SELF_TRIANGLES: u32 = 7;
/// The prefilter's source (every probe cube) and destination (one level).
pub const BINDING_FILTER_SRC: u32 = 0;
pub const BINDING_FILTER_DST: u32 = 1;
/// Side of the DFG table (cos theta_v by roughness).
pub const DFG_SIZE: u32 = 32;

/// The distance pyramid compute passes' set: the probe depth image (sampled),
/// the level read and the level written (storage images).
pub const BINDING_DEPTH: u32 = 0;
pub const BINDING_LEVEL_SRC: u32 = 1;
pub const BINDING_LEVEL_DST: u32 = 2;
/// Their workgroup is this many texels square.
pub const DISTANCE_LOCAL_SIZE: u32 = 8;

/// Set 1 of the reference: the output pixels, a dynamic uniform block of its
/// parameters, and (hardware paths) the top-level acceleration structure.
pub const BINDING_OUTPUT: u32 = 0;
pub const BINDING_REFERENCE: u32 = 1;
pub const BINDING_TLAS: u32 = 2;
/// The reference compute shaders' workgroup is this many pixels square.
pub const REFERENCE_LOCAL_SIZE: u32 = 8;

/// With the probe array, distances, planar probes and the two environment
/// samplers: 21 samplers a stage,
/// under the 32 that lavapipe before Mesa 25 allows (maxPerStageDescriptorSamplers).
pub const MAX_TEXTURES: u32 = 16;
pub const MAX_LIGHTS: u32 = 8;

pub const MATERIAL_UNLIT: u32 = 0;
pub const MATERIAL_LAMBERT: u32 = 1;
pub const MATERIAL_MIRROR: u32 = 2;

pub const ENV_COLOR: u32 = 0;
pub const ENV_EQUIRECT: u32 = 1;
pub const ENV_FACES: u32 = 2;

/// `Draw.params.y` for a mirror that shows the environment (probe slots are >= 0).
pub const REFLECT_ENVIRONMENT: i32 = -1;
/// `Draw.params.y` for a mirror that traces its reflected ray (lookup "trace").
pub const REFLECT_TRACE: i32 = -2;

/// `Draw.params.z`: how a mirror looks its probe up.
pub const LOOKUP_INFINITE: u32 = 0;
pub const LOOKUP_BOX: u32 = 1;
pub const LOOKUP_DISTANCE: u32 = 2;
pub const LOOKUP_HYBRID: u32 = 3;
/// A mirror with a planar probe (whatever `lookup` says for cubes).
pub const LOOKUP_PLANAR: u32 = 4;

pub const SHADER_DEFINES: &[(&str, u32)] = &[
    ("SET_SCENE", SET_SCENE),
    ("SET_TECHNIQUE", SET_TECHNIQUE),
    ("SET_MARCH_TARGET", SET_MARCH_TARGET),
    ("BINDING_FRAME", BINDING_FRAME),
    ("BINDING_RAYS", BINDING_RAYS),
    ("BINDING_MARCHES", BINDING_MARCHES),
    ("BINDING_TRACE_TARGET", BINDING_TRACE_TARGET),
    ("TRACE_LOCAL_SIZE", TRACE_LOCAL_SIZE),
    ("BINDING_VIEWS", BINDING_VIEWS),
    ("BINDING_MATERIALS", BINDING_MATERIALS),
    ("BINDING_TEXTURES", BINDING_TEXTURES),
    ("BINDING_ENV_CUBE", BINDING_ENV_CUBE),
    ("BINDING_ENV_EQUIRECT", BINDING_ENV_EQUIRECT),
    ("BINDING_BVH_NODES", BINDING_BVH_NODES),
    ("BINDING_TRIANGLES", BINDING_TRIANGLES),
    ("BVH_STACK", BVH_STACK),
    ("BINDING_DRAWS", BINDING_DRAWS),
    ("BINDING_PROBES", BINDING_PROBES),
    ("BINDING_DISTANCES", BINDING_DISTANCES),
    ("BINDING_PLANAR", BINDING_PLANAR),
    ("BINDING_FILTERED", BINDING_FILTERED),
    ("BINDING_DFG", BINDING_DFG),
    ("BINDING_SELF_NODES", BINDING_SELF_NODES),
    ("BINDING_SELF_TRIANGLES", BINDING_SELF_TRIANGLES),
    ("BINDING_FILTER_SRC", BINDING_FILTER_SRC),
    ("BINDING_FILTER_DST", BINDING_FILTER_DST),
    ("DFG_SIZE", DFG_SIZE),
    ("BINDING_DEPTH", BINDING_DEPTH),
    ("BINDING_LEVEL_SRC", BINDING_LEVEL_SRC),
    ("BINDING_LEVEL_DST", BINDING_LEVEL_DST),
    ("DISTANCE_LOCAL_SIZE", DISTANCE_LOCAL_SIZE),
    ("BINDING_OUTPUT", BINDING_OUTPUT),
    ("BINDING_REFERENCE", BINDING_REFERENCE),
    ("BINDING_TLAS", BINDING_TLAS),
    ("REFERENCE_LOCAL_SIZE", REFERENCE_LOCAL_SIZE),
    ("MAX_TEXTURES", MAX_TEXTURES),
    ("MAX_LIGHTS", MAX_LIGHTS),
    ("MATERIAL_UNLIT", MATERIAL_UNLIT),
    ("MATERIAL_LAMBERT", MATERIAL_LAMBERT),
    ("MATERIAL_MIRROR", MATERIAL_MIRROR),
    ("ENV_COLOR", ENV_COLOR),
    ("ENV_EQUIRECT", ENV_EQUIRECT),
    ("ENV_FACES", ENV_FACES),
    ("REFLECT_TRACE", REFLECT_TRACE as u32),
    ("LOOKUP_INFINITE", LOOKUP_INFINITE),
    ("LOOKUP_BOX", LOOKUP_BOX),
    ("LOOKUP_DISTANCE", LOOKUP_DISTANCE),
    ("LOOKUP_HYBRID", LOOKUP_HYBRID),
    ("LOOKUP_PLANAR", LOOKUP_PLANAR),
];
