#version 460
// The reference's miss: nothing hit (the environment is shaded by the caller).
#extension GL_EXT_ray_tracing : require
#include "rt_payload.glsl"

layout(location = 0) rayPayloadInEXT RtPayload payload;

void main() {
    payload.hit = 0u;
}
