#version 450
// Final raster, fragment stage: L = albedo/pi * (E_direct * shadow + E_indirect).
// Direct light is evaluated per fragment by default, shadowed by the spot's shadow map
// with a 3x3 percentage-closer filter. The base colour texture, if any, is sampled here
// per fragment from one atlas (see scene_gpu.rs for why an atlas).
#include "common.glsl"

layout(set = 0, binding = BINDING_FRAME_DIRECT_SHADOW_MAP) uniform sampler2DShadow direct_shadow_map;
// Per texture: xy = offset, zw = size of its rectangle in the atlas (uv units).
layout(std430, set = 0, binding = BINDING_FRAME_TEXTURE_RECTS) readonly buffer TextureRects { vec4 texture_rects[]; };
layout(set = 0, binding = BINDING_FRAME_ATLAS) uniform sampler2D atlas;

layout(location = 0) in vec3 world_pos;
layout(location = 1) in vec3 world_nrm;
layout(location = 2) in vec3 surface_albedo;
layout(location = 3) in vec3 indirect;
layout(location = 4) in vec3 direct_per_vertex;
layout(location = 5) in vec2 uv;
layout(location = 6) flat in int texture_index;
layout(location = 0) out vec4 out_color;

// Fraction of the 3x3 neighbourhood lit. The receiver is pushed along its normal by about
// a texel's footprint before projecting (normal-offset bias): a depth map stores one depth
// per texel, so without it a lit surface shadows itself in a moire of "acne", and a
// constant bias alone is either too small at grazing angles or detaches shadows (peter
// panning) head-on.
float direct_visibility(vec3 x, vec3 n) {
    vec4 clip = frame.light_view_proj * vec4(x + n * frame.direct_normal_offset, 1.0);
    if (clip.w <= 0.0) return 0.0;
    vec3 ndc = clip.xyz / clip.w;
    vec2 st = ndc.xy * 0.5 + 0.5;
    vec2 texel = vec2(frame.direct_texel_u, frame.direct_texel_v);
    float lit = 0.0;
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            lit += texture(direct_shadow_map, vec3(st + vec2(dx, dy) * texel, ndc.z));
        }
    }
    return lit / 9.0;
}

// glTF's REPEAT wrapping, inside the texture's atlas rectangle. The atlas stores linear
// values decoded from sRGB by the format (R8G8B8A8_SRGB).
vec3 base_color() {
    if (texture_index < 0) return surface_albedo;
    vec4 rect = texture_rects[texture_index];
    vec2 st = rect.xy + fract(uv) * rect.zw;
    return surface_albedo * textureLod(atlas, st, 0.0).rgb;
}

void main() {
    vec3 n = normalize(world_nrm);
    vec3 direct = frame.direct_per_vertex == 1u ? direct_per_vertex : direct_irradiance(world_pos, n);
    direct *= direct_visibility(world_pos, n);
    vec3 radiance = base_color() / PI * (direct + indirect);
    // Exposure 1, linear radiance; the sRGB attachment encodes it and clamps at 1.
    out_color = vec4(radiance, 1.0);
}
