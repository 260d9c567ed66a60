#version 460
#define TRACE
#include "mesh_fragment.glsl"
