#version 450
// The overlay panel, drawn 1:1 from the window's top-left corner: the texel under the
// pixel, with straight alpha for the blend. The texture is sRGB, so the colours the CPU
// wrote as sRGB bytes come out as they were meant, blended in linear light.
#extension GL_EXT_samplerless_texture_functions : require

layout(set = 0, binding = 0) uniform texture2D panel;

layout(location = 0) out vec4 color;

void main() {
    color = texelFetch(panel, ivec2(gl_FragCoord.xy), 0);
}
