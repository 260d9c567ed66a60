#version 460
// Lookup "hybrid"'s trace pass: one invocation per ray the main pass
// appended (glsl/include/rays.glsl), dispatched indirectly by their count.
// Each traces its ray as lookup "trace" does (trace.glsl) and writes the
// weighted radiance, with the pixel's flag, into the main pass's colour.
// A pixel may list two rays (a farther mirror fragment, then a nearer one),
// but only the one whose index its alpha holds is traced, so no two
// invocations write one pixel.
#define NO_IMPLICIT_LOD
#include "trace_rays_main.glsl"
