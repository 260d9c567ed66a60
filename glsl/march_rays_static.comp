#version 460
// march_rays.comp selecting textures with a switch (devices without dynamic
// indexing).
#define NO_IMPLICIT_LOD
#define STATIC_INDEXING
#include "march_rays_main.glsl"
