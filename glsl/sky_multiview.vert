#version 460
#define MULTIVIEW
#include "sky_vertex.glsl"
