// The body of reference.comp and reference_static.comp (which selects textures
// with a switch, for devices without dynamic indexing).
// The ray-traced reference: exact mirror reflections through the BVH, the same
// shading as the rasterizer (shading.glsl), jittered samples box-filtered per pixel.
#define NO_PUSH_CONSTANTS
#include "shading.glsl"
#include "bvh.glsl"

#if defined(STATIC_INDEXING)
#include "static_index.glsl"
#else
vec3 sample_texture_lod(int i, vec2 uv) {
    return textureLod(textures[i], uv, 0.0).rgb;
}
#endif

layout(local_size_x = 8, local_size_y = 8) in;

layout(std140, set = 0, binding = BINDING_REFERENCE) uniform Reference {
    ivec4 size;       // width, height, samples per pixel, bounces
    vec4 params;      // x: ray offset off a surface; y: sample index base
} ref;

layout(std430, set = 0, binding = BINDING_OUTPUT) buffer Output {
    vec4 pixels[];
};

uint pcg(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

float rand(inout uint seed) {
    seed = pcg(seed);
    return float(seed >> 8) / 16777216.0;
}

// Radiance along a camera ray: a ray may reflect off mirrors at most
// `bounces` times; a mirror hit with none left shows the environment in the
// reflected direction.
vec3 radiance(vec3 o, vec3 d) {
    vec3 throughput = vec3(1.0);
    int bounces = ref.size.w;
    for (int done = 0; ; ++done) {
        Hit h;
        if (!trace(o, d, 3.0e38, h)) {
            return throughput * env_radiance(d);
        }
        Triangle tr = tris[h.tri];
        Draw m = draws[floatBitsToUint(tr.p[0].w)];
        float w = 1.0 - h.u - h.v;
        vec3 n = normalize(tr.n[0].xyz * w + tr.n[1].xyz * h.u + tr.n[2].xyz * h.v);
        vec3 p = o + d * h.t;
        if (m.params.x == MATERIAL_MIRROR) {
            vec3 r = reflect(d, n);
            throughput *= m.color.rgb;
            if (done >= bounces) {
                return throughput * env_radiance(r);
            }
            vec3 g = normalize(cross(tr.p[1].xyz - tr.p[0].xyz, tr.p[2].xyz - tr.p[0].xyz));
            o = p + g * ref.params.x;
            d = r;
            continue;
        }
        vec3 base = m.color.rgb;
        if (m.params.y >= 0) {
            vec2 uv = tr.uv01.xy * w + tr.uv01.zw * h.u + tr.uv2.xy * h.v;
            base *= sample_texture_lod(m.params.y, uv);
        }
        vec3 c = m.params.x == MATERIAL_LAMBERT ? lambert(base, n, p, passes[0]) : base;
        return throughput * c;
    }
}

void main() {
    uvec2 px = gl_GlobalInvocationID.xy;
    if (px.x >= uint(ref.size.x) || px.y >= uint(ref.size.y)) {
        return;
    }
    uint index = px.y * uint(ref.size.x) + px.x;
    uint seed = pcg(index * 9781u + uint(ref.params.y) * 6271u + 1u);
    vec3 sum = vec3(0.0);
    int spp = ref.size.z;
    for (int s = 0; s < spp; ++s) {
        // One sample centred when spp is 1, else jittered over the pixel.
        vec2 jitter = spp == 1 ? vec2(0.5) : vec2(rand(seed), rand(seed));
        // Row 0 is the top of the image: NDC y = +1 (the main pass's flipped viewport).
        vec2 ndc = vec2((float(px.x) + jitter.x) / float(ref.size.x) * 2.0 - 1.0,
                        1.0 - (float(px.y) + jitter.y) / float(ref.size.y) * 2.0);
        vec4 q = passes[0].clip_to_world * vec4(ndc, 1.0, 1.0);
        sum += radiance(vec3(0.0), normalize(q.xyz / q.w));
    }
    pixels[index] += vec4(sum, float(spp));
}
