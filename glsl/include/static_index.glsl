// Texture lookups with constant indices, for devices without
// shaderSampledImageArrayDynamicIndexing (lavapipe before Mesa 23): a switch
// over every slot. The index is the same for a whole draw, so every invocation
// takes the same branch. Sizes match MAX_TEXTURES (probes: raster.glsl).
#ifndef STATIC_INDEX_GLSL
#define STATIC_INDEX_GLSL

#include "bindings.glsl"

#if MAX_TEXTURES != 16
#error "regenerate static_index.glsl for the new array sizes"
#endif

#if !defined(NO_IMPLICIT_LOD)
vec3 sample_texture(int i, vec2 uv) {
    switch (i) {
    case 0: return texture(textures[0], uv).rgb;
    case 1: return texture(textures[1], uv).rgb;
    case 2: return texture(textures[2], uv).rgb;
    case 3: return texture(textures[3], uv).rgb;
    case 4: return texture(textures[4], uv).rgb;
    case 5: return texture(textures[5], uv).rgb;
    case 6: return texture(textures[6], uv).rgb;
    case 7: return texture(textures[7], uv).rgb;
    case 8: return texture(textures[8], uv).rgb;
    case 9: return texture(textures[9], uv).rgb;
    case 10: return texture(textures[10], uv).rgb;
    case 11: return texture(textures[11], uv).rgb;
    case 12: return texture(textures[12], uv).rgb;
    case 13: return texture(textures[13], uv).rgb;
    case 14: return texture(textures[14], uv).rgb;
    case 15: return texture(textures[15], uv).rgb;
    }
    return vec3(1.0);
}
#endif

vec3 sample_texture_lod(int i, vec2 uv) {
    switch (i) {
    case 0: return textureLod(textures[0], uv, 0.0).rgb;
    case 1: return textureLod(textures[1], uv, 0.0).rgb;
    case 2: return textureLod(textures[2], uv, 0.0).rgb;
    case 3: return textureLod(textures[3], uv, 0.0).rgb;
    case 4: return textureLod(textures[4], uv, 0.0).rgb;
    case 5: return textureLod(textures[5], uv, 0.0).rgb;
    case 6: return textureLod(textures[6], uv, 0.0).rgb;
    case 7: return textureLod(textures[7], uv, 0.0).rgb;
    case 8: return textureLod(textures[8], uv, 0.0).rgb;
    case 9: return textureLod(textures[9], uv, 0.0).rgb;
    case 10: return textureLod(textures[10], uv, 0.0).rgb;
    case 11: return textureLod(textures[11], uv, 0.0).rgb;
    case 12: return textureLod(textures[12], uv, 0.0).rgb;
    case 13: return textureLod(textures[13], uv, 0.0).rgb;
    case 14: return textureLod(textures[14], uv, 0.0).rgb;
    case 15: return textureLod(textures[15], uv, 0.0).rgb;
    }
    return vec3(1.0);
}

#endif
