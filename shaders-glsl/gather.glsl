// The LightWave per-vertex gather: for every vertex, the sum over all VPLs of
//   I_v * max(0, n.d^) * e(chi) / max(|d|^2, d_min^2),  d = p_v - x,  cos chi = omega_v . (-d^),
// where the VPL's lobe e is the thesis's "extended viewable range" (1 + cos chi)/2 for the
// volume wave, or a diffuse surface's max(0, cos chi) for the surface wave, then times the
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
// intensity.w is the lobe's code w: e = max(0, a + b cos chi), a = (1 - w)/2, b = (1 + w)/2,
// so both lobes cost the same two multiply-adds and no branch.
vec3 vpl_irradiance(vec3 x, vec3 n, vec3 p, vec3 omega, vec4 intensity, float d_min2) {
    vec3 d = p - x;
    float nd = dot(n, d);
    if (nd <= 0.0) return vec3(0.0);
    float dist2 = dot(d, d);
    float inv = inversesqrt(dist2);
    float emission = max(0.0, (0.5 - 0.5 * intensity.w) - (0.5 + 0.5 * intensity.w) * dot(omega, d) * inv);
    return intensity.rgb * (nd * inv * emission / max(dist2, d_min2));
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
            part += vpl_irradiance(x, n, vpls[j].position.xyz, vpls[j].normal.xyz, vpls[j].intensity, d_min2);
        }
        sum += vis * part;
    }
    return sum;
}
