#version 460
// Lookup "hybrid"'s march pass: one invocation per mirror ray the main pass
// listed (glsl/include/rays.glsl), dispatched indirectly by their count. Each
// marches its ray through its probe's distance pyramid as the main pass would
// (march.glsl) and writes the probe's answer into the main pass's colour, or
// lists the ray for the trace pass where the probe cannot answer. Only the
// ray whose index its pixel's alpha holds is marched, so no two invocations
// write one pixel.
#define NO_IMPLICIT_LOD
#include "march_rays_main.glsl"
