#version 450
// Final raster, vertex stage: pulls the vertex by gl_VertexIndex and passes on the
// per-vertex indirect irradiance from the gather, which the rasterizer then interpolates
// across the triangle (the thesis shades indirect light per vertex).
#include "common.glsl"

layout(std430, set = 0, binding = BINDING_FRAME_IRRADIANCE) readonly buffer Irradiance { vec4 irradiance[]; };
// xy = uv, z = texture index (or -1), w = unused.
layout(std430, set = 0, binding = BINDING_FRAME_TEXCOORDS) readonly buffer Texcoords { vec4 texcoords[]; };

layout(location = 0) out vec3 world_pos;
layout(location = 1) out vec3 world_nrm;
layout(location = 2) out vec3 surface_albedo;
layout(location = 3) out vec3 indirect;
layout(location = 4) out vec3 direct_per_vertex;
layout(location = 5) out vec2 uv;
layout(location = 6) flat out int texture_index;

void main() {
    uint v = gl_VertexIndex;
    vec3 p = world_position(v);
    vec3 n = world_normal(v);
    world_pos = p;
    world_nrm = n;
    surface_albedo = albedo[v].rgb;
    indirect = frame.mode == MODE_DIRECT ? vec3(0.0) : irradiance[v].rgb;
    // The thesis's per-vertex direct light (unshadowed), used only with direct_per_vertex == 1.
    direct_per_vertex = frame.direct_per_vertex == 1u ? direct_irradiance(p, n) : vec3(0.0);
    uv = texcoords[v].xy;
    texture_index = int(texcoords[v].z);
    gl_Position = frame.view_proj * vec4(p, 1.0);
}
