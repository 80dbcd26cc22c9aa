// The LightWave per-vertex gather (DESIGN §2): for every vertex, the sum over all VPLs of
//   I_v * max(0, n.d^) * O(chi) / max(|d|^2, d_min^2),  d = p_v - x,  O = (1 + cos chi)/2,
// where cos chi = omega_v . (-d^) is the seed's "extended viewable range", then times the
// vertex's indirect visibility. Two schedules of the same math share this file:
// gather_tiled.comp for GPUs, gather_blocked.comp for CPU devices (lavapipe).
#include "common.glsl"
#include "visibility.glsl"

struct Vpl { vec4 position; vec4 normal; vec4 intensity; };
layout(std430, set = 0, binding = 4) writeonly buffer Irradiance { vec4 irradiance[]; };
layout(std430, set = 0, binding = 5) readonly buffer Vpls { Vpl vpls[]; };
// x = V_ind, y = the number of depth tests behind it.
layout(std430, set = 0, binding = 10) writeonly buffer Visibility { vec4 visibility[]; };

// The same value as the CPU reference, arranged for speed: no normalised direction
// vector (both cosines come from dot products with d and one inverse square root), and
// VPLs behind the receiver's plane (n.d <= 0: half of them for a typical wall) skip the
// rest. Neighbouring vertices share a wall, so the branch is coherent across a SIMD
// group and really skips work. n.d <= 0 also covers |d| = 0, so there is no 0/0.
vec3 vpl_irradiance(vec3 x, vec3 n, vec3 p, vec3 omega, vec3 intensity, float d_min2) {
    vec3 d = p - x;
    float nd = dot(n, d);
    if (nd <= 0.0) return vec3(0.0);
    float dist2 = dot(d, d);
    float inv = inversesqrt(dist2);
    float obliquity = 0.5 - 0.5 * dot(omega, d) * inv;
    return intensity * (nd * inv * obliquity / max(dist2, d_min2));
}

// Writes both outputs. With global visibility V_ind multiplies the whole gather (the
// seed's one visibility per vertex); clustered sums already carry theirs.
void store_vertex(uint v, vec2 vis, vec3 sum) {
    irradiance[v] = vec4(clustered() ? sum : sum * vis.x, 0.0);
    visibility[v] = vec4(vis, 0.0, 0.0);
}

// The clustered gather of one vertex: per cluster, one test, then its VPLs.
vec3 clustered_sum(vec3 x, vec3 n, float global_v, float d_min2) {
    vec3 sum = vec3(0.0);
    uint count = frame.clusters.x;
    for (uint c = 0u; c < count; ++c) {
        uvec4 cl = clusters[c];
        float vis = cluster_visibility(c, x, n, global_v);
        vec3 part = vec3(0.0);
        for (uint j = cl.x; j < cl.x + cl.y; ++j) {
            part += vpl_irradiance(x, n, vpls[j].position.xyz, vpls[j].normal.xyz, vpls[j].intensity.rgb, d_min2);
        }
        sum += vis * part;
    }
    return sum;
}
