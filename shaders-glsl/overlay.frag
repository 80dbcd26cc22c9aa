#version 450
// egui's colour times its font atlas, both premultiplied and in sRGB (gamma) space, as
// egui composes them; the pipeline blends premultiplied alpha. On an sRGB target the
// hardware encodes what we output, so the gamma colour is decoded to linear first.

#include "interface.glsl"

layout(set = 0, binding = BINDING_OVERLAY_ATLAS) uniform sampler2D atlas;

layout(push_constant) uniform Overlay {
    vec2 screen_points;
    vec2 uv_scale;
    uint srgb_target;
} overlay;

layout(location = 0) in vec2 uv;
layout(location = 1) in vec4 color;

layout(location = 0) out vec4 out_color;

// The sRGB transfer function, inverted (IEC 61966-2-1).
vec3 linear_from_gamma(vec3 gamma) {
    vec3 low = gamma / 12.92;
    vec3 high = pow((gamma + 0.055) / 1.055, vec3(2.4));
    return mix(high, low, lessThanEqual(gamma, vec3(0.04045)));
}

void main() {
    vec4 gamma = color * texture(atlas, uv);
    out_color = overlay.srgb_target != 0u ? vec4(linear_from_gamma(gamma.rgb), gamma.a) : gamma;
}
