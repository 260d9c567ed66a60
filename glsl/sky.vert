#version 460
#include "sky_vertex.glsl"
