#version 460
// trace_rays.comp selecting textures with a switch (devices without dynamic
// indexing).
#define NO_IMPLICIT_LOD
#define STATIC_INDEXING
#include "trace_rays_main.glsl"
