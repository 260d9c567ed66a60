// Lookup "hybrid": the main pass lists its mirror rays for the march pass
// (glsl/march_rays.comp), which answers what the probes can and lists the
// rest for the trace pass (glsl/trace_rays.comp), which traces each and
// writes its pixel. Each list's header is its pass's indirect dispatch.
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

// A mirror ray for the march pass.
struct MarchRay {
    vec4 origin;       // xyz: the mirror point (view-relative); w: its draw (int bits)
    vec4 direction;    // xyz: the reflected direction; w: the pixel's flag (LOOKED_UP)
    vec4 trace_origin; // xyz: where a trace of the ray starts (off the surface)
    uvec4 pixel;       // x: the pixel (x | y << 16); yzw: the mirror's weight (float bits)
};

layout(std430, set = SET_SCENE, binding = BINDING_MARCHES) buffer Marches {
    uint march_count;      // rays appended (past the list's length: the rest marched in place)
    uint march_groups[3];  // the march pass's workgroups
    MarchRay marches[];
};

#endif
