#version 460
// The reference's closest hit: which triangle, where on it.
#extension GL_EXT_ray_tracing : require
#include "rt_payload.glsl"

layout(location = 0) rayPayloadInEXT RtPayload payload;
hitAttributeEXT vec2 barycentrics;

void main() {
    payload.t = gl_HitTEXT;
    payload.tri = uint(gl_PrimitiveID);
    payload.u = barycentrics.x;
    payload.v = barycentrics.y;
    payload.hit = 1u;
}
