#version 460
#include "reference_main.glsl"
