// Descriptor bindings, array sizes and enum values shared by the shaders and the
// host: the one place they are defined. build.rs `include!`s this file and hands
// every entry of SHADER_DEFINES to the GLSL compiler as a #define, so this file
// must stay free of `use` and crate paths.

/// Uniform buffer: environment kind, colour, SH irradiance.
pub const BINDING_FRAME: u32 = 0;
/// Storage buffer: one `Pass` per view (main camera, each probe face).
pub const BINDING_PASSES: u32 = 1;
/// Storage buffer: one `Draw` per object per pass origin.
pub const BINDING_DRAWS: u32 = 2;
/// Array of `MAX_TEXTURES` sampler2D: material textures.
pub const BINDING_TEXTURES: u32 = 3;
/// samplerCube: the environment given as six faces.
pub const BINDING_ENV_CUBE: u32 = 4;
/// sampler2D: the environment given as a lat-long image.
pub const BINDING_ENV_EQUIRECT: u32 = 5;
/// Array of `MAX_PROBES` samplerCube: the dynamic cubemaps.
pub const BINDING_PROBES: u32 = 6;
/// Ray-traced reference only: storage buffers of BVH nodes and triangles, the
/// output pixels, and a uniform block of its parameters.
pub const BINDING_BVH_NODES: u32 = 7;
pub const BINDING_TRIANGLES: u32 = 8;
pub const BINDING_OUTPUT: u32 = 9;
pub const BINDING_REFERENCE: u32 = 10;
/// The reference's hardware path: the top-level acceleration structure.
pub const BINDING_TLAS: u32 = 11;

/// With MAX_PROBES and the two environment samplers: 30 samplers a stage, under
/// the 32 that lavapipe before Mesa 25 allows (maxPerStageDescriptorSamplers).
pub const MAX_TEXTURES: u32 = 16;
pub const MAX_PROBES: u32 = 12;
pub const MAX_LIGHTS: u32 = 8;

pub const MATERIAL_UNLIT: u32 = 0;
pub const MATERIAL_LAMBERT: u32 = 1;
pub const MATERIAL_MIRROR: u32 = 2;

pub const ENV_COLOR: u32 = 0;
pub const ENV_EQUIRECT: u32 = 1;
pub const ENV_FACES: u32 = 2;

/// `Draw.params.z` for a mirror that shows the environment (probe slots are >= 0).
pub const REFLECT_ENVIRONMENT: i32 = -1;
/// `Draw.params.z` for a mirror that traces its reflected ray (lookup "trace").
pub const REFLECT_TRACE: i32 = -2;

/// `Draw.params.w`: how a mirror looks its probe up.
pub const LOOKUP_INFINITE: u32 = 0;
pub const LOOKUP_BOX: u32 = 1;
pub const LOOKUP_DISTANCE: u32 = 2;

pub const SHADER_DEFINES: &[(&str, u32)] = &[
    ("BINDING_FRAME", BINDING_FRAME),
    ("BINDING_PASSES", BINDING_PASSES),
    ("BINDING_DRAWS", BINDING_DRAWS),
    ("BINDING_TEXTURES", BINDING_TEXTURES),
    ("BINDING_ENV_CUBE", BINDING_ENV_CUBE),
    ("BINDING_ENV_EQUIRECT", BINDING_ENV_EQUIRECT),
    ("BINDING_PROBES", BINDING_PROBES),
    ("BINDING_BVH_NODES", BINDING_BVH_NODES),
    ("BINDING_TRIANGLES", BINDING_TRIANGLES),
    ("BINDING_OUTPUT", BINDING_OUTPUT),
    ("BINDING_REFERENCE", BINDING_REFERENCE),
    ("BINDING_TLAS", BINDING_TLAS),
    ("MAX_TEXTURES", MAX_TEXTURES),
    ("MAX_PROBES", MAX_PROBES),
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
];
