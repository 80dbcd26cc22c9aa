#version 450
// Depth-only pass: the scene seen from a light (the spot, or later a VPL).
// The stored depth is the exact projected depth: no raster depth bias. The bias is
// applied where the map is *read* (a normal offset), so a test can compare the stored
// values with the CPU's projection exactly, and every reader uses one rule.

layout(std430, set = 0, binding = 0) readonly buffer Positions { vec4 positions[]; };
layout(push_constant) uniform Push { mat4 light_view_proj; } push;

void main() {
    gl_Position = push.light_view_proj * vec4(positions[gl_VertexIndex].xyz, 1.0);
}
