// What a BVH is made of, for the scene's tree (bvh.glsl) and the mirrors'
// own trees (self_trace.glsl): src/gpu_scene/bvh.rs writes both.
#ifndef BVH_TYPES_GLSL
#define BVH_TYPES_GLSL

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

struct Hit {
    float t;
    uint tri;
    float u;
    float v;
};

bool hit_box(vec3 o, vec3 inv_d, vec3 lo, vec3 hi, float t_max) {
    vec3 t0 = (lo - o) * inv_d;
    vec3 t1 = (hi - o) * inv_d;
    vec3 a = min(t0, t1);
    vec3 b = max(t0, t1);
    float enter = max(max(a.x, a.y), max(a.z, 0.0));
    float leave = min(min(b.x, b.y), min(b.z, t_max));
    return enter <= leave;
}

#endif
