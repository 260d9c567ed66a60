// Descriptor set 0: the scene as every renderer sees it (src/gpu_scene/view.rs
// mirrors every block; numbers come from src/gpu_scene/bindings.rs).
#ifndef BINDINGS_GLSL
#define BINDINGS_GLSL

struct Light {
    // w = 0: xyz is the direction the light travels; w = 1: xyz is a point
    // light's position relative to the view origin.
    vec4 position;
    vec4 color;
};

layout(std140, set = SET_SCENE, binding = BINDING_FRAME) uniform Frame {
    ivec4 env_kind;   // x: ENV_COLOR, ENV_EQUIRECT or ENV_FACES
    vec4 env_color;   // rgb: the constant environment
    vec4 sh[9];       // rgb: SH projection of the environment's radiance
    vec4 scene;       // x: 1e-5 scene diagonals; y: scene diagonal; z: 1 with lookup "hybrid";
                      // w: texel_pixels (march.glsl's probe_too_coarse)
} frame;

// One camera. Positions are relative to its origin (the camera's eye, or a
// probe's centre), so world_to_clip holds a rotation and a projection only.
struct View {
    mat4 world_to_clip;
    mat4 clip_to_world;
    ivec4 counts;     // x: number of lights
    Light lights[MAX_LIGHTS];
};

layout(std430, set = SET_SCENE, binding = BINDING_VIEWS) readonly buffer Views {
    View views[];     // views[0]: the main camera
};

// One per scene object, in object order: a BVH triangle's object index names it.
struct Material {
    vec4 color;       // unlit colour, lambert albedo or mirror tint
    ivec4 params;     // x: MATERIAL_*, y: texture slot or -1; mirrors: z: Fresnel, w: roughness bits
};

layout(std430, set = SET_SCENE, binding = BINDING_MATERIALS) readonly buffer Materials {
    Material materials[];
};

layout(set = SET_SCENE, binding = BINDING_TEXTURES) uniform sampler2D textures[MAX_TEXTURES];
layout(set = SET_SCENE, binding = BINDING_ENV_CUBE) uniform samplerCube env_cube;
layout(set = SET_SCENE, binding = BINDING_ENV_EQUIRECT) uniform sampler2D env_equirect;

#endif
