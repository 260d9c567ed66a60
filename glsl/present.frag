#version 460
// The viewer's present pass: box-filters the main pass's supersampled colour
// down to the window (the same average, in the same order, as the PNG
// writer's LinearImage::downsample), draws the overlay's text, and encodes
// sRGB (with a UNORM swapchain) exactly as scene::env::linear_to_srgb8 does,
// after the scene's exposure and tone map (output::tone_map).

layout(set = 0, binding = 0) uniform sampler2D main_color;

// src/view/text.rs writes this block: the text grid (one ASCII code per
// cell, rows top to bottom) and the 8x8 font (two words per glyph, a byte
// per row, bit 0 the leftmost pixel).
layout(set = 0, binding = 1, std430) readonly buffer Overlay {
    uint cols;
    uint rows;
    uint scale;
    uint margin;
    uint font[256];
    uint text[];
} overlay;

layout(push_constant) uniform Push {
    uint ssaa;
    uint encode_srgb;
    uint show_overlay;
    uint tonemap;    // 0: clamp, 1: ACES (Narkowicz 2015)
    float scale;     // 2^exposure
} pc;

vec3 tone_map(vec3 x) {
    x *= pc.scale;
    if (pc.tonemap == 1u) {
        x = max(x, vec3(0.0));
        x = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
    }
    return clamp(x, 0.0, 1.0);
}

layout(location = 0) out vec4 out_color;

float srgb_encode(float x) {
    x = clamp(x, 0.0, 1.0);
    float s = x <= 0.0031308 ? x * 12.92 : 1.055 * pow(x, 1.0 / 2.4) - 0.055;
    // Quantised here, so the UNORM store (round to nearest) keeps the code.
    return floor(s * 255.0 + 0.5) / 255.0;
}

// Text is white on a darkened box; pixels outside the box are untouched.
vec3 with_overlay(ivec2 p, vec3 c) {
    int s = int(overlay.scale);
    int m = int(overlay.margin);
    ivec2 box = ivec2(overlay.cols, overlay.rows) * 8 * s + 2 * m;
    if (overlay.cols == 0u || p.x >= box.x || p.y >= box.y) {
        return c;
    }
    ivec2 q = (p - m) / s;
    if (p.x < m || p.y < m || q.x >= int(overlay.cols) * 8 || q.y >= int(overlay.rows) * 8) {
        return c * 0.2;
    }
    ivec2 cell = q / 8;
    ivec2 bit = q % 8;
    uint code = overlay.text[cell.y * int(overlay.cols) + cell.x] & 127u;
    uint word = overlay.font[code * 2u + uint(bit.y / 4)];
    uint row = (word >> (8u * uint(bit.y % 4))) & 255u;
    return ((row >> uint(bit.x)) & 1u) != 0u ? vec3(1.0) : c * 0.2;
}

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    int k = int(pc.ssaa);
    vec3 acc = vec3(0.0);
    for (int dy = 0; dy < k; ++dy) {
        for (int dx = 0; dx < k; ++dx) {
            acc += texelFetch(main_color, p * k + ivec2(dx, dy), 0).rgb;
        }
    }
    vec3 c = tone_map(acc * (1.0 / float(k * k)));
    if (pc.show_overlay != 0u) {
        c = with_overlay(p, c);
    }
    if (pc.encode_srgb != 0u) {
        c = vec3(srgb_encode(c.r), srgb_encode(c.g), srgb_encode(c.b));
    }
    out_color = vec4(c, 1.0);
}
