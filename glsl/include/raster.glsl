// Descriptor set 1 of the rasterizer and its push constants (src/render/
// mirrors them): the draws of every view origin and the probe cubes.
#ifndef RASTER_GLSL
#define RASTER_GLSL

#include "bindings.glsl"

struct Draw {
    mat4 object_to_world;   // to view-origin-relative world space
    mat4 normal_to_world;   // inverse transpose of the upper 3x3
    ivec4 params;           // x: object index (its material), y: probe slot,
                            // REFLECT_ENVIRONMENT or REFLECT_TRACE, z: LOOKUP_*
    vec4 probe;             // mirrors: probe centre (view-relative); w: reflections left to trace
    vec4 box_min;           // mirrors: proxy box of the box lookup (view-relative)
    vec4 box_max;
};

layout(std430, set = SET_TECHNIQUE, binding = BINDING_DRAWS) readonly buffer Draws {
    Draw draws[];
};

layout(set = SET_TECHNIQUE, binding = BINDING_PROBES) uniform samplerCube probes[MAX_PROBES];

layout(push_constant) uniform Push {
    uint view_index;
    uint draw_index;
} pc;

#if MAX_PROBES != 12
#error "update sample_probe4's switch for the new MAX_PROBES"
#endif

// Probe i in direction dir. Without dynamic indexing (lavapipe before Mesa 23)
// a switch over constant indices; the index is the same for a whole draw, so
// every invocation takes the same branch.
vec4 sample_probe4(int i, vec3 dir) {
#if defined(STATIC_INDEXING)
    switch (i) {
    case 0: return textureLod(probes[0], dir, 0.0);
    case 1: return textureLod(probes[1], dir, 0.0);
    case 2: return textureLod(probes[2], dir, 0.0);
    case 3: return textureLod(probes[3], dir, 0.0);
    case 4: return textureLod(probes[4], dir, 0.0);
    case 5: return textureLod(probes[5], dir, 0.0);
    case 6: return textureLod(probes[6], dir, 0.0);
    case 7: return textureLod(probes[7], dir, 0.0);
    case 8: return textureLod(probes[8], dir, 0.0);
    case 9: return textureLod(probes[9], dir, 0.0);
    case 10: return textureLod(probes[10], dir, 0.0);
    case 11: return textureLod(probes[11], dir, 0.0);
    }
    return vec4(0.0);
#else
    return textureLod(probes[i], dir, 0.0);
#endif
}

#endif
