#version 460
#define LAYERED
#include "sky_vertex.glsl"
