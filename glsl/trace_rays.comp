#version 460
// Lookup "hybrid"'s trace pass: one invocation per ray the march pass (or a
// main pass fragment past a full march list) appended
// (glsl/include/rays.glsl), dispatched indirectly by their count.
// Each traces its ray as lookup "trace" does (trace.glsl) and writes the
// weighted radiance, with the pixel's flag, into the main pass's colour.
// Only the ray whose index its pixel's alpha holds is traced, so no two
// invocations write one pixel.
#define NO_IMPLICIT_LOD
#include "trace_rays_main.glsl"
