// What the ray-tracing pipeline's closest-hit and miss shaders hand back to
// the reference's ray-generation shader.
#ifndef RT_PAYLOAD_GLSL
#define RT_PAYLOAD_GLSL

struct RtPayload {
    float t;
    uint tri;
    float u;
    float v;
    uint hit;
};

#endif
