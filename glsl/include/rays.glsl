// Lookup "hybrid": the rays the main pass could not answer from a probe,
// appended for the trace pass (glsl/trace_rays.comp), which traces each and
// writes its pixel. The list's header is the trace pass's indirect dispatch.
#ifndef RAYS_GLSL
#define RAYS_GLSL

#include "bindings.glsl"

struct Ray {
    vec4 origin;      // xyz: where the ray starts (view-relative); w: reflections left (int bits)
    vec4 direction;   // xyz: the ray's direction; w: the pixel's flag (mesh_fragment.glsl)
    uvec4 pixel;      // x: the pixel (x | y << 16); yzw: the weight's rgb (float bits)
};

layout(std430, set = SET_SCENE, binding = BINDING_RAYS) buffer Rays {
    uint ray_count;      // rays appended (may pass the list's length: the rest traced in place)
    uint ray_groups[3];  // the trace pass's workgroups: x grows with the count, y = z = 1
    Ray rays[];
};

#endif
