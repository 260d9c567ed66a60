#version 460
// As march_rays_self.comp, selecting textures with a switch (devices without
// dynamic indexing).
#define NO_IMPLICIT_LOD
#define STATIC_INDEXING
#define TRACE
#define SELF_TRACE
#include "march_rays_main.glsl"
