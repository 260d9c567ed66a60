// The ray-traced reference's scene: a BVH over camera-relative triangles
// (src/gpu_scene/bvh.rs builds it) and a closest-hit traversal.
#ifndef BVH_GLSL
#define BVH_GLSL

#include "bindings.glsl"
#include "bvh_types.glsl"

layout(std430, set = SET_SCENE, binding = BINDING_BVH_NODES) readonly buffer Nodes {
    Node nodes[];
};

layout(std430, set = SET_SCENE, binding = BINDING_TRIANGLES) readonly buffer Triangles {
    Triangle tris[];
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
// The software walk (bvh_walk.glsl) over the scene's tree, from its root.
#define BVH_WALK walk_scene
#define BVH_NODE(i) nodes[i]
#define BVH_TRI(i) tris[i]
#include "bvh_walk.glsl"
#undef BVH_WALK
#undef BVH_NODE
#undef BVH_TRI

// The nearest front-facing triangle along o + t d, t in (0, t_max). Back faces
// are culled, as the rasterizer culls them.
bool trace(vec3 o, vec3 d, float t_max, out Hit hit) {
    return walk_scene(0u, o, d, t_max, hit);
}
#endif

#endif
