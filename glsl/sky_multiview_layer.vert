#version 460
#define MULTIVIEW
#define WRITE_LAYER
#include "sky_vertex.glsl"
