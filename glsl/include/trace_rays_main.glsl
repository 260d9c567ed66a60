// The body of trace_rays.comp and trace_rays_static.comp. Set 1 is the
// rasterizer's (its DFG table shades a rough mirror a ray meets), set 2 the
// pass's own, as the march pass's.
#include "raster.glsl"
#include "trace.glsl"
#include "rays.glsl"

layout(local_size_x = TRACE_LOCAL_SIZE) in;

layout(set = SET_MARCH_TARGET, binding = BINDING_TRACE_TARGET, rgba32f) uniform image2D target;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= min(ray_count, uint(rays.length()))) {
        return;
    }
    Ray ray = rays[i];
    ivec2 px = unpack_pixel(ray.pixel.x);
    // A nearer fragment drawn later covered the one that appended the ray
    // (the march pass appends only for pixels it still owns).
    if (imageLoad(target, px).a != owned_flag(ray.direction.w, i)) {
        return;
    }
    vec3 weight = uintBitsToFloat(ray.pixel.yzw);
    vec3 radiance = trace_radiance(ray.origin.xyz, ray.direction.xyz, floatBitsToInt(ray.origin.w));
    imageStore(target, px, vec4(weight * radiance, ray.direction.w));
}
