#version 450
// Depth-only pass: the scene seen from a light (the spot, or a VPL).
// The stored depth is the exact projected depth: no raster depth bias. The bias is
// applied where the map is *read* (a normal offset), so a test can compare the stored
// values with the CPU's projection exactly, and every reader uses one rule.

#include "interface.glsl"

layout(std430, set = 0, binding = BINDING_SHADOW_POSITIONS) readonly buffer Positions { vec4 positions[]; };
layout(std430, set = 0, binding = BINDING_SHADOW_OBJECT_OF_VERTEX) readonly buffer ObjectOfVertex { uint object_of_vertex[]; };
layout(std430, set = 0, binding = BINDING_SHADOW_OBJECT_TRANSFORMS) readonly buffer ObjectTransforms { mat4 object_transforms[]; };
layout(push_constant) uniform Push { mat4 light_view_proj; } push;

void main() {
    uint v = gl_VertexIndex;
    vec4 world = object_transforms[object_of_vertex[v]] * vec4(positions[v].xyz, 1.0);
    gl_Position = push.light_view_proj * world;
}
