#version 460
// As march_rays.comp, with mirrors that trace their own mesh first (self_trace.glsl;
// TRACE: where its march cannot answer, the trace pass traces the ray).
#define NO_IMPLICIT_LOD
#define TRACE
#define SELF_TRACE
#include "march_rays_main.glsl"
