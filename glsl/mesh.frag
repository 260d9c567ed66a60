#version 460
#include "mesh_fragment.glsl"
