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
    vec4 direction;    // xyz: the reflected direction; w: the pixel's ray cone
                       // (march.glsl's pack_cone)
    vec4 normal;       // xyz: the surface's normal there (a trace starts off the surface
                       // along it); w: reflections left (int bits)
    uvec4 pixel;       // x: the pixel (x | y << 16); yzw: the mirror's weight (float bits)
};

layout(std430, set = SET_SCENE, binding = BINDING_MARCHES) buffer Marches {
    uint march_count;      // rays appended (past the list's length: the rest marched in place)
    uint march_groups[3];  // the march pass's workgroups
    MarchRay marches[];
};

// A listed ray's pixel: (x, y) packed as x | y << 16, and back.
uint pack_pixel(uvec2 px) {
    return px.x | (px.y << 16);
}

ivec2 unpack_pixel(uint packed) {
    return ivec2(packed & 0xffffu, packed >> 16);
}

// What a pixel's alpha holds while entry `index` of a list owns it: the
// pixel's flag plus 8 (index + 1), exact in a float for up to 2^20
// entries (a list holds MAX_RAYS, 2^20). The flags owned run from 1 to 8
// (march.glsl), so no two (flag, index) give one value: only flag 8 is 0
// mod 8, and flag 0 (not a mirror) is never owned. The pass that reads the
// list skips an entry whose pixel no longer holds this (a nearer fragment
// covered it).
float owned_flag(float flag, uint index) {
    return flag + 8.0 * float(index + 1u);
}

// Appends `ray` to the ray list and raises the trace pass's group count;
// false (and nothing stored) where the list is full.
bool append_ray(Ray ray, out uint index) {
    index = atomicAdd(ray_count, 1u);
    if (index >= uint(rays.length())) {
        return false;
    }
    atomicMax(ray_groups[0], index / uint(TRACE_LOCAL_SIZE) + 1u);
    rays[index] = ray;
    return true;
}

// The same for the march list and the march pass.
bool append_march(MarchRay ray, out uint index) {
    index = atomicAdd(march_count, 1u);
    if (index >= uint(marches.length())) {
        return false;
    }
    atomicMax(march_groups[0], index / uint(TRACE_LOCAL_SIZE) + 1u);
    marches[index] = ray;
    return true;
}

#endif
