// The GGX lobe as the split sum samples it (N = V = R, Karis 2013): shared
// by the probes' rough levels (glsl/probe_filter.comp) and the environment
// over a rough mirror's lobe (shading.glsl's env_prefiltered), so both blur
// alike.
#ifndef LOBE_GLSL
#define LOBE_GLSL

// Point i of the n-point Hammersley set.
vec2 hammersley(uint i, uint n) {
    return vec2((float(i) + 0.5) / float(n), float(bitfieldReverse(i)) * 2.3283064365386963e-10);
}

// An orthonormal frame (t, b, n) about the unit direction n.
void lobe_frame(vec3 n, out vec3 t, out vec3 b) {
    t = normalize(abs(n.y) < 0.999 ? cross(vec3(0.0, 1.0, 0.0), n) : cross(vec3(1.0, 0.0, 0.0), n));
    b = cross(n, t);
}

// The direction l that the lobe of alpha^2 `a2` about n (frame t, b) sends
// the sample point u to: a microfacet normal h drawn from the normal
// distribution, n reflected about it. `cos_h` is n.h.
vec3 lobe_direction(vec3 n, vec3 t, vec3 b, float a2, vec2 u, out float cos_h) {
    cos_h = sqrt((1.0 - u.x) / (1.0 + (a2 - 1.0) * u.x));
    float sin_h = sqrt(max(1.0 - cos_h * cos_h, 0.0));
    float phi = 2.0 * 3.14159265358979 * u.y;
    vec3 h = t * (sin_h * cos(phi)) + b * (sin_h * sin(phi)) + n * cos_h;
    return 2.0 * dot(n, h) * h - n;
}

#endif
