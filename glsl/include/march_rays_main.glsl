// The body of march_rays.comp and march_rays_static.comp.
#include "trace.glsl"
#include "march.glsl"
#include "rays.glsl"

layout(local_size_x = TRACE_LOCAL_SIZE) in;

layout(set = SET_MARCH_TARGET, binding = BINDING_TRACE_TARGET, rgba32f) uniform image2D target;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= min(march_count, uint(marches.length()))) {
        return;
    }
    MarchRay ray = marches[i];
    ivec2 px = unpack_pixel(ray.pixel.x);
    // A nearer fragment drawn later covered the one that listed the ray.
    if (imageLoad(target, px).a != owned_flag(ray.direction.w, i)) {
        return;
    }
    Draw d = draws[floatBitsToInt(ray.origin.w)];
    vec3 weight = uintBitsToFloat(ray.pixel.yzw);
    vec3 r = ray.direction.xyz;
    // What the main pass's mirror does in place (mesh_fragment.glsl's
    // reflection), with the same functions.
    March m = hybrid_march(d, ray.origin.xyz, r);
    vec3 c;
    float flag = LOOKED_UP;
    if (m.status == MARCH_SKY) {
        c = env_radiance(r);
    } else {
        vec4 seen = sample_probe4(d.params.y, d.params.w, m.dir);
        c = seen.rgb;
        if (m.status == MARCH_UNKNOWN || seen.a < 0.0) {
            flag = TRACED_HYBRID + float(m.status == MARCH_UNKNOWN ? m.why : WHY_MIRROR);
            int left = floatBitsToInt(ray.trace_origin.w);
            uint j;
            if (append_ray(Ray(vec4(ray.trace_origin.xyz, intBitsToFloat(left)), vec4(r, flag), ray.pixel), j)) {
                // The trace pass writes the pixel.
                imageStore(target, px, vec4(0.0, 0.0, 0.0, owned_flag(flag, j)));
                return;
            }
            c = trace_radiance(ray.trace_origin.xyz, r, left);
        }
    }
    imageStore(target, px, vec4(weight * c, flag));
}
