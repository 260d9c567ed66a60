// The ray-traced reference's scene: a BVH over camera-relative triangles
// (src/gpu_scene/bvh.rs builds it) and a closest-hit traversal.
#ifndef BVH_GLSL
#define BVH_GLSL

#include "bindings.glsl"

struct Triangle {
    vec4 p[3];      // corners; p[0].w holds the object index (as bits)
    vec4 n[3];      // vertex normals
    vec4 uv01;      // uv0.xy, uv1.xy
    vec4 uv2;       // uv2.xy
};

struct Node {
    vec4 lo;        // bounds; w: first child, or first triangle (bits)
    vec4 hi;        // bounds; w: triangle count (bits), 0 for an inner node
};

layout(std430, set = SET_SCENE, binding = BINDING_BVH_NODES) readonly buffer Nodes {
    Node nodes[];
};

layout(std430, set = SET_SCENE, binding = BINDING_TRIANGLES) readonly buffer Triangles {
    Triangle tris[];
};

struct Hit {
    float t;
    uint tri;
    float u;
    float v;
};

#if defined(RT_PIPELINE)
#extension GL_EXT_ray_tracing : require
#include "rt_payload.glsl"
layout(set = SET_TECHNIQUE, binding = BINDING_TLAS) uniform accelerationStructureEXT tlas;
layout(location = 0) rayPayloadEXT RtPayload payload;

// Through the ray-tracing pipeline: the closest-hit shader reports the
// triangle (primitive index = the BVH's triangle index) and barycentrics.
bool trace(vec3 o, vec3 d, float t_max, out Hit hit) {
    payload.hit = 0u;
    traceRayEXT(tlas, gl_RayFlagsOpaqueEXT | gl_RayFlagsCullBackFacingTrianglesEXT, 0xff, 0, 0, 0, o, 0.0, d, t_max, 0);
    hit.t = payload.hit != 0u ? payload.t : t_max;
    hit.tri = payload.tri;
    hit.u = payload.u;
    hit.v = payload.v;
    return payload.hit != 0u;
}
#elif defined(RAY_QUERY)
#extension GL_EXT_ray_query : require
layout(set = SET_TECHNIQUE, binding = BINDING_TLAS) uniform accelerationStructureEXT tlas;

// The same query through the hardware API: the acceleration structure holds
// these triangles in this order, so the primitive index is the triangle's.
bool trace(vec3 o, vec3 d, float t_max, out Hit hit) {
    rayQueryEXT q;
    rayQueryInitializeEXT(q, tlas, gl_RayFlagsOpaqueEXT | gl_RayFlagsCullBackFacingTrianglesEXT, 0xff, o, 0.0, d, t_max);
    while (rayQueryProceedEXT(q)) {
    }
    hit.t = t_max;
    hit.tri = 0u;
    hit.u = 0.0;
    hit.v = 0.0;
    if (rayQueryGetIntersectionTypeEXT(q, true) != gl_RayQueryCommittedIntersectionTriangleEXT) {
        return false;
    }
    vec2 b = rayQueryGetIntersectionBarycentricsEXT(q, true);
    hit.t = rayQueryGetIntersectionTEXT(q, true);
    hit.tri = uint(rayQueryGetIntersectionPrimitiveIndexEXT(q, true));
    hit.u = b.x;
    hit.v = b.y;
    return true;
}
#else
bool hit_box(vec3 o, vec3 inv_d, vec3 lo, vec3 hi, float t_max) {
    vec3 t0 = (lo - o) * inv_d;
    vec3 t1 = (hi - o) * inv_d;
    vec3 a = min(t0, t1);
    vec3 b = max(t0, t1);
    float enter = max(max(a.x, a.y), max(a.z, 0.0));
    float leave = min(min(b.x, b.y), min(b.z, t_max));
    return enter <= leave;
}

// The nearest front-facing triangle along o + t d, t in (0, t_max). Back faces
// are culled, as the rasterizer culls them.
bool trace(vec3 o, vec3 d, float t_max, out Hit hit) {
    hit.t = t_max;
    hit.tri = 0u;
    hit.u = 0.0;
    hit.v = 0.0;
    bool found = false;
    // No zero components: 1/0 times a zero distance would be NaN.
    vec3 safe = mix(vec3(1e-30), d, greaterThan(abs(d), vec3(1e-30)));
    vec3 inv_d = 1.0 / safe;
    // Deep enough for every tree built (Bvh::check_depth refuses deeper ones).
    uint stack[BVH_STACK];
    int sp = 0;
    stack[sp++] = 0u;
    while (sp > 0) {
        Node nd = nodes[stack[--sp]];
        if (!hit_box(o, inv_d, nd.lo.xyz, nd.hi.xyz, hit.t)) {
            continue;
        }
        uint first = floatBitsToUint(nd.lo.w);
        uint count = floatBitsToUint(nd.hi.w);
        if (count == 0u) {
            if (sp < BVH_STACK - 1) {
                stack[sp++] = first;
                stack[sp++] = first + 1u;
            }
            continue;
        }
        for (uint i = first; i < first + count; ++i) {
            vec3 p0 = tris[i].p[0].xyz;
            vec3 e1 = tris[i].p[1].xyz - p0;
            vec3 e2 = tris[i].p[2].xyz - p0;
            vec3 pv = cross(d, e2);
            float det = dot(e1, pv);
            if (det <= 0.0) {
                continue; // back-facing or edge-on
            }
            float inv = 1.0 / det;
            vec3 tv = o - p0;
            float u = dot(tv, pv) * inv;
            if (u < 0.0 || u > 1.0) {
                continue;
            }
            vec3 qv = cross(tv, e1);
            float v = dot(d, qv) * inv;
            if (v < 0.0 || u + v > 1.0) {
                continue;
            }
            float t = dot(e2, qv) * inv;
            if (t > 0.0 && t < hit.t) {
                hit.t = t;
                hit.tri = i;
                hit.u = u;
                hit.v = v;
                found = true;
            }
        }
    }
    return found;
}
#endif

#endif
