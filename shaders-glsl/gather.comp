#version 450
// The LightWave per-vertex gather (DESIGN §2): for every vertex, the sum over all VPLs of
//   I_v * max(0, n.d^) * O(chi) / max(|d|^2, d_min^2),  d = p_v - x,  O = (1 + cos chi)/2,
// where cos chi = omega_v . (-d^) is the seed's "extended viewable range".
//
// Each workgroup walks the VPL list in tiles: the group loads TILE VPLs into shared
// memory once (one VPL per thread, coalesced), then every thread reads them from there.
// That turns N_vpl global loads per vertex into N_vpl / TILE per thread.
#include "common.glsl"
#include "visibility.glsl"

#define TILE 128
layout(local_size_x = TILE) in;

struct Vpl { vec4 position; vec4 normal; vec4 intensity; };
layout(std430, set = 0, binding = 4) writeonly buffer Irradiance { vec4 irradiance[]; };
layout(std430, set = 0, binding = 5) readonly buffer Vpls { Vpl vpls[]; };
// x = V_ind, y = the number of depth tests behind it.
layout(std430, set = 0, binding = 10) writeonly buffer Visibility { vec4 visibility[]; };

shared vec4 tile_position[TILE];
shared vec4 tile_normal[TILE];
shared vec4 tile_intensity[TILE];

vec3 vpl_irradiance(vec3 x, vec3 n, vec3 p, vec3 omega, vec3 intensity, float d_min2) {
    vec3 d = p - x;
    float dist2 = dot(d, d);
    // |d| = 0 gives d^ = 0 and so a zero contribution, like the CPU reference.
    vec3 dir = dist2 > 0.0 ? d * inversesqrt(dist2) : vec3(0.0);
    float receiver = max(dot(n, dir), 0.0);
    float obliquity = 0.5 * (1.0 - dot(omega, dir));
    return intensity * (receiver * obliquity / max(dist2, d_min2));
}

void main() {
    uint v = gl_GlobalInvocationID.x;
    uint vertex_count = frame.counts.x;
    uint vpl_count = frame.counts.y;
    bool in_range = v < vertex_count;
    vec3 x = in_range ? world_position(v) : vec3(0.0);
    vec3 n = in_range ? world_normal(v) : vec3(0.0);
    float d_min2 = frame.gather.x;

    vec3 sum = vec3(0.0);
    for (uint base = 0u; base < vpl_count; base += TILE) {
        uint i = base + gl_LocalInvocationID.x;
        // Threads past the end load a zero-intensity VPL, so the inner loop needs no test.
        uint slot = gl_LocalInvocationID.x;
        tile_position[slot] = vec4(0.0);
        tile_normal[slot] = vec4(0.0);
        tile_intensity[slot] = vec4(0.0);
        if (i < vpl_count) {
            tile_position[slot] = vpls[i].position;
            tile_normal[slot] = vpls[i].normal;
            tile_intensity[slot] = vpls[i].intensity;
        }
        barrier();
        for (uint j = 0u; j < TILE; ++j) {
            sum += vpl_irradiance(x, n, tile_position[j].xyz, tile_normal[j].xyz, tile_intensity[j].rgb, d_min2);
        }
        barrier();
    }
    if (in_range) {
        // V_ind multiplies the whole gather: the seed's one visibility per vertex.
        vec2 vis = indirect_visibility(x, n);
        irradiance[v] = vec4(sum * vis.x, 0.0);
        visibility[v] = vec4(vis, 0.0, 0.0);
    }
}
