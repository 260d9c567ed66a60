// Descriptor set 0 and push constants, as the host lays them out
// (src/render/gpu.rs mirrors every block; numbers come from src/render/bindings.rs).
#ifndef BINDINGS_GLSL
#define BINDINGS_GLSL

struct Light {
    // w = 0: xyz is the direction the light travels; w = 1: xyz is a point
    // light's position relative to the pass origin.
    vec4 position;
    vec4 color;
};

layout(std140, set = 0, binding = BINDING_FRAME) uniform Frame {
    ivec4 env_kind;   // x: ENV_COLOR, ENV_EQUIRECT or ENV_FACES
    vec4 env_color;   // rgb: the constant environment
    vec4 sh[9];       // rgb: SH projection of the environment's radiance
    vec4 scene;       // x: traced rays start this far off a surface; y: scene diagonal
} frame;

// One view. Positions are relative to the pass origin (the camera's eye, or
// the probe's centre), so world_to_clip holds a rotation and a projection only.
struct Pass {
    mat4 world_to_clip;
    mat4 clip_to_world;
    ivec4 counts;     // x: number of lights
    Light lights[MAX_LIGHTS];
};

layout(std430, set = 0, binding = BINDING_PASSES) readonly buffer Passes {
    Pass passes[];
};

struct Draw {
    mat4 object_to_world;   // to pass-origin-relative world space
    mat4 normal_to_world;   // inverse transpose of the upper 3x3
    vec4 color;             // unlit colour, lambert albedo or mirror tint
    ivec4 params;           // x: material, y: texture slot or -1,
                            // z: probe slot, -1 (environment) or REFLECT_TRACE, w: LOOKUP_*
    vec4 probe;             // mirrors: probe centre (pass-relative); w: reflections left to trace
    vec4 box_min;           // mirrors: proxy box of the box lookup (pass-relative)
    vec4 box_max;
};

layout(std430, set = 0, binding = BINDING_DRAWS) readonly buffer Draws {
    Draw draws[];
};

layout(set = 0, binding = BINDING_TEXTURES) uniform sampler2D textures[MAX_TEXTURES];
layout(set = 0, binding = BINDING_ENV_CUBE) uniform samplerCube env_cube;
layout(set = 0, binding = BINDING_ENV_EQUIRECT) uniform sampler2D env_equirect;
layout(set = 0, binding = BINDING_PROBES) uniform samplerCube probes[MAX_PROBES];

#if !defined(NO_PUSH_CONSTANTS)
layout(push_constant) uniform Push {
    uint pass_index;
    uint draw_index;
} pc;
#endif

#endif
