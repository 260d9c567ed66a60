// GGX microfacets for rough mirrors in the reference: isotropic alpha
// (= roughness squared), separable Smith masking-shadowing G = G1(wo) G1(wi),
// and sampling of the visible normals (Heitz 2018, "Sampling the GGX
// Distribution of Visible Normals"), with which one sample's weight is
// F(wo.h) G1(wi): D, G1(wo) and the Jacobian of the reflection cancel.
#ifndef GGX_GLSL
#define GGX_GLSL

uint g_seed = 1u;

uint pcg(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

// Uniform in [0, 1).
float rand(inout uint seed) {
    seed = pcg(seed);
    return float(seed >> 8) / 16777216.0;
}

// Smith's G1 for GGX at a direction of cosine c to the normal.
float smith_g1(float c, float alpha) {
    float c2 = c * c;
    float tan2 = max(1.0 - c2, 0.0) / max(c2, 1.0e-12);
    return 2.0 / (1.0 + sqrt(1.0 + alpha * alpha * tan2));
}

// A microfacet normal visible from unit `wo` (above the surface of unit
// normal `n`), distributed as D_wo(h) = G1(wo) max(wo.h, 0) D(h) / (wo.n).
vec3 sample_ggx_vndf(vec3 wo, vec3 n, float alpha, float u1, float u2) {
    // Tangent frame around n.
    vec3 t = normalize(abs(n.z) < 0.999 ? cross(vec3(0.0, 0.0, 1.0), n) : cross(vec3(1.0, 0.0, 0.0), n));
    vec3 b = cross(n, t);
    vec3 v = vec3(dot(wo, t), dot(wo, b), dot(wo, n));
    // The view stretched to the hemisphere configuration.
    vec3 vh = normalize(vec3(alpha * v.x, alpha * v.y, v.z));
    float lensq = vh.x * vh.x + vh.y * vh.y;
    vec3 t1 = lensq > 0.0 ? vec3(-vh.y, vh.x, 0.0) * inversesqrt(lensq) : vec3(1.0, 0.0, 0.0);
    vec3 t2 = cross(vh, t1);
    float r = sqrt(u1);
    float phi = 2.0 * PI * u2;
    float p1 = r * cos(phi);
    float p2 = r * sin(phi);
    float s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * sqrt(max(1.0 - p1 * p1, 0.0)) + s * p2;
    vec3 nh = p1 * t1 + p2 * t2 + sqrt(max(1.0 - p1 * p1 - p2 * p2, 0.0)) * vh;
    vec3 h = normalize(vec3(alpha * nh.x, alpha * nh.y, max(nh.z, 0.0)));
    return normalize(h.x * t + h.y * b + h.z * n);
}

#endif
