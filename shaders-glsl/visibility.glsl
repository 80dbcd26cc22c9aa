// Indirect visibility V_ind per vertex (DESIGN §3), from the indirect shadow maps.
// The CPU reference (src/lightwave/visibility.rs) follows exactly these rules:
//  - a vertex is projected from x + n * normal_offset (the map's own offset, see
//    shadows.rs), so a surface does not shadow itself;
//  - behind the map's eye (w <= 0) or outside the map, a test has no answer: the map
//    knows nothing there. --outside-map decides: left out of the mean (default), or
//    counted as lit (indirect_size.z = 1);
//  - a test reads the nearest texel, floor(uv * size), unfiltered, and is lit when the
//    vertex's depth is <= the stored depth.

#define MAX_INDIRECT_MAPS 64

struct IndirectMap { mat4 view_proj; vec4 params; };  // params.x = normal offset (m)
layout(std430, set = 0, binding = 7) readonly buffer IndirectMaps { IndirectMap indirect_maps[]; };
layout(set = 0, binding = 8) uniform texture2D indirect_depth[MAX_INDIRECT_MAPS];
layout(set = 0, binding = 9) uniform sampler nearest_sampler;

// lavapipe (and other drivers) lack shaderSampledImageArrayDynamicIndexing, so the map
// array is only ever indexed with constants: a switch over every slot.
#define FETCH(i) case i: return texelFetch(sampler2D(indirect_depth[i], nearest_sampler), texel, 0).r;
float fetch_depth(uint map, ivec2 texel) {
    switch (map) {
        FETCH(0) FETCH(1) FETCH(2) FETCH(3) FETCH(4) FETCH(5) FETCH(6) FETCH(7)
        FETCH(8) FETCH(9) FETCH(10) FETCH(11) FETCH(12) FETCH(13) FETCH(14) FETCH(15)
        FETCH(16) FETCH(17) FETCH(18) FETCH(19) FETCH(20) FETCH(21) FETCH(22) FETCH(23)
        FETCH(24) FETCH(25) FETCH(26) FETCH(27) FETCH(28) FETCH(29) FETCH(30) FETCH(31)
        FETCH(32) FETCH(33) FETCH(34) FETCH(35) FETCH(36) FETCH(37) FETCH(38) FETCH(39)
        FETCH(40) FETCH(41) FETCH(42) FETCH(43) FETCH(44) FETCH(45) FETCH(46) FETCH(47)
        FETCH(48) FETCH(49) FETCH(50) FETCH(51) FETCH(52) FETCH(53) FETCH(54) FETCH(55)
        FETCH(56) FETCH(57) FETCH(58) FETCH(59) FETCH(60) FETCH(61) FETCH(62) FETCH(63)
    }
    return 1.0;
}

// Projection of a vertex into map m: xy = texture coordinates, z = depth, w = 1 if in
// front of the map's eye, else 0.
vec4 project_into(uint m, vec3 x, vec3 n) {
    vec4 clip = indirect_maps[m].view_proj * vec4(x + n * indirect_maps[m].params.x, 1.0);
    if (clip.w <= 0.0) return vec4(0.0);
    vec3 ndc = clip.xyz / clip.w;
    return vec4(ndc.xy * 0.5 + 0.5, ndc.z, 1.0);
}

// One depth test of depth z against map m at uv: (lit, answered), each 0 or 1.
vec2 depth_test(uint m, vec2 uv, float z) {
    if (uv.x < 0.0 || uv.y < 0.0 || uv.x >= 1.0 || uv.y >= 1.0) return vec2(0.0);
    ivec2 texel = ivec2(floor(uv * frame.indirect_size.xy));
    return vec2(z <= fetch_depth(m, texel) ? 1.0 : 0.0, 1.0);
}

bool unanswered_is_lit() { return frame.indirect_size.z > 0.5; }

// V_ind from (lit, answered) of `tests` tests: the mean of the answered ones (1 when none
// answered), or, with unanswered counted as lit, (lit + unanswered) / tests.
vec2 mean_of_answered(vec2 lit_answered, float tests) {
    float v;
    if (unanswered_is_lit()) {
        v = tests > 0.0 ? (lit_answered.x + tests - lit_answered.y) / tests : 1.0;
    } else {
        v = lit_answered.y > 0.0 ? lit_answered.x / lit_answered.y : 1.0;
    }
    return vec2(v, tests);
}

// One accurate test: the vertex against map m.
vec2 accurate_test(uint m, vec3 x, vec3 n) {
    vec4 p = project_into(m, x, n);
    return p.w > 0.0 ? depth_test(m, p.xy, p.z) : vec2(0.0);
}

// Accurate: one test per map. The calls are written out with constant map numbers, so
// after inlining every fetch names its texture directly: a loop index would leave the
// 64-way switch in fetch_depth, which a CPU device executes for all slots.
#define ACCURATE(M) if (uint(M) < maps) sum += accurate_test(uint(M), x, n);
vec2 accurate_visibility(vec3 x, vec3 n) {
    uint maps = frame.shadows.y;
    vec2 sum = vec2(0.0);
    ACCURATE(0) ACCURATE(1) ACCURATE(2) ACCURATE(3) ACCURATE(4) ACCURATE(5) ACCURATE(6) ACCURATE(7)
    ACCURATE(8) ACCURATE(9) ACCURATE(10) ACCURATE(11) ACCURATE(12) ACCURATE(13) ACCURATE(14) ACCURATE(15)
    ACCURATE(16) ACCURATE(17) ACCURATE(18) ACCURATE(19) ACCURATE(20) ACCURATE(21) ACCURATE(22) ACCURATE(23)
    ACCURATE(24) ACCURATE(25) ACCURATE(26) ACCURATE(27) ACCURATE(28) ACCURATE(29) ACCURATE(30) ACCURATE(31)
    ACCURATE(32) ACCURATE(33) ACCURATE(34) ACCURATE(35) ACCURATE(36) ACCURATE(37) ACCURATE(38) ACCURATE(39)
    ACCURATE(40) ACCURATE(41) ACCURATE(42) ACCURATE(43) ACCURATE(44) ACCURATE(45) ACCURATE(46) ACCURATE(47)
    ACCURATE(48) ACCURATE(49) ACCURATE(50) ACCURATE(51) ACCURATE(52) ACCURATE(53) ACCURATE(54) ACCURATE(55)
    ACCURATE(56) ACCURATE(57) ACCURATE(58) ACCURATE(59) ACCURATE(60) ACCURATE(61) ACCURATE(62) ACCURATE(63)
    return mean_of_answered(sum, float(maps));
}

// Test s of pair (i, j), given the vertex's projections into both maps: the in-between
// coordinate at t = s / (S + 1); the first half reads map i with depth z_i, the second
// map j with z_j. A pair with a projection behind its eye has no segment: no answer.
vec2 integrated_test(vec4 pi, vec4 pj, uint i, uint j, uint s, uint steps) {
    if (pi.w <= 0.0 || pj.w <= 0.0) return vec2(0.0);
    float t = float(s) / float(steps + 1u);
    vec2 uv = mix(pi.xy, pj.xy, t);
    return t <= 0.5 ? depth_test(i, uv, pi.z) : depth_test(j, uv, pj.z);
}

// Integrated: for each of the 10 pairs (i, j), S + 2 tests along the segment between the
// vertex's two projections. Interpolating between two maps' coordinates is the seed's
// way to get more shadows than maps.
// The pairs are written out with constant map numbers for the same reason as above.
#define PAIR(I, J) for (uint s = 0u; s <= steps + 1u; ++s) sum += integrated_test(p##I, p##J, uint(I), uint(J), s, steps);
vec2 integrated_visibility(vec3 x, vec3 n) {
    vec4 p0 = project_into(0u, x, n), p1 = project_into(1u, x, n), p2 = project_into(2u, x, n);
    vec4 p3 = project_into(3u, x, n), p4 = project_into(4u, x, n);
    uint steps = frame.shadows.z;
    vec2 sum = vec2(0.0);
    PAIR(0, 1) PAIR(0, 2) PAIR(0, 3) PAIR(0, 4) PAIR(1, 2) PAIR(1, 3) PAIR(1, 4) PAIR(2, 3) PAIR(2, 4) PAIR(3, 4)
    return mean_of_answered(sum, float((steps + 2u) * 10u));
}

// (V_ind, number of tests) for the frame's method.
vec2 indirect_visibility(vec3 x, vec3 n) {
    if (frame.shadows.x == VIS_ACCURATE) return accurate_visibility(x, n);
    if (frame.shadows.x == VIS_INTEGRATED) return integrated_visibility(x, n);
    return vec2(1.0, 0.0);
}

// --- Clustered visibility (ours; --visibility clustered) --------------------------------
// Instead of one V_ind for the whole gather, every VPL takes the answer of the test that
// stands for it: its nearest shadow-mapped VPL (accurate), or its nearest interpolated
// position (integrated). The CPU sorts the VPLs by that test, so a cluster is a range of
// the VPL buffer and the shader needs no per-VPL array: test once, then sum the range.

// Per cluster: x = first VPL, y = VPL count, z = map (accurate) or pair i, w = j | s << 8.
layout(std430, set = 0, binding = 16) readonly buffer Clusters { uvec4 clusters[]; };

bool clustered() { return frame.shadows.w == 1u && frame.shadows.x != VIS_NONE; }

// The visibility cluster c's VPLs get at this vertex: its test's answer; without one
// (outside the map), lit or the vertex's global V_ind, by --outside-map.
float cluster_visibility(uint c, vec3 x, vec3 n, float global_v) {
    uvec4 cl = clusters[c];
    vec2 answer;
    if (frame.shadows.x == VIS_ACCURATE) {
        answer = accurate_test(cl.z, x, n);
    } else {
        uint i = cl.z, j = cl.w & 255u, s = cl.w >> 8;
        answer = integrated_test(project_into(i, x, n), project_into(j, x, n), i, j, s, frame.shadows.z);
    }
    return answer.y > 0.0 ? answer.x : (unanswered_is_lit() ? 1.0 : global_v);
}
