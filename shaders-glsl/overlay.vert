#version 450
// The overlay: egui's meshes, pulled from a storage buffer by gl_VertexIndex (the draw's
// vertex offset included). egui's vertex is 20 bytes: a position in points, a texture
// coordinate on egui's font atlas, and a premultiplied sRGB colour in four bytes.

#include "interface.glsl"

layout(set = 0, binding = BINDING_OVERLAY_VERTICES) readonly buffer Vertices { float vertex_floats[]; };

layout(push_constant) uniform Overlay {
    // The target's size in egui's points (pixels over the window's scale factor).
    vec2 screen_points;
    // egui's atlas size over the texture's: egui's UVs are fractions of its atlas, which
    // sits in the top-left corner of a larger, fixed texture.
    vec2 uv_scale;
    // 1 when the target is an sRGB format (the fragment shader then outputs linear).
    uint srgb_target;
} overlay;

layout(location = 0) out vec2 uv;
layout(location = 1) out vec4 color;

const uint FLOATS_PER_VERTEX = 5u;

void main() {
    uint at = uint(gl_VertexIndex) * FLOATS_PER_VERTEX;
    vec2 points = vec2(vertex_floats[at], vertex_floats[at + 1u]);
    uv = vec2(vertex_floats[at + 2u], vertex_floats[at + 3u]) * overlay.uv_scale;
    // Color32 is r, g, b, a in memory: the lowest byte of the little-endian word is red.
    color = unpackUnorm4x8(floatBitsToUint(vertex_floats[at + 4u]));
    // Points from the top-left corner to Vulkan's clip space, where +y is down.
    gl_Position = vec4(points / overlay.screen_points * 2.0 - 1.0, 0.0, 1.0);
}
