// Shared declarations: the frame uniforms and the scene's structure-of-arrays buffers.
// Every stage that includes this sees the same set-0 layout (src/lightwave/shading.rs).

const float PI = 3.14159265358979;

// The binding numbers, the modes and visibility methods, and the FrameUniforms block
// (`frame`), generated from src/lightwave/interface.rs.
#include "interface.glsl"
#include "frame_uniforms.glsl"

// One vec4 per vertex and attribute: a thread reading vertex i touches 16 contiguous
// bytes, so a warp's loads coalesce.
layout(std430, set = 0, binding = BINDING_FRAME_POSITIONS) readonly buffer Positions { vec4 positions[]; };
layout(std430, set = 0, binding = BINDING_FRAME_NORMALS) readonly buffer Normals { vec4 normals[]; };
layout(std430, set = 0, binding = BINDING_FRAME_ALBEDO) readonly buffer Albedo { vec4 albedo[]; };

// Objects move by their transform (rest pose = identity): positions and normals stay as
// uploaded, and a vertex finds its object's matrix through its object index. Moving an
// object rewrites one mat4, not the scene.
layout(std430, set = 0, binding = BINDING_FRAME_OBJECT_OF_VERTEX) readonly buffer ObjectOfVertex { uint object_of_vertex[]; };
layout(std430, set = 0, binding = BINDING_FRAME_OBJECT_TRANSFORMS) readonly buffer ObjectTransforms { mat4 object_transforms[]; };

vec3 world_position(uint v) {
    return (object_transforms[object_of_vertex[v]] * vec4(positions[v].xyz, 1.0)).xyz;
}

// Transforms are rigid or uniformly scaled, so mat3(M) keeps normals perpendicular.
vec3 world_normal(uint v) {
    return normalize(mat3(object_transforms[object_of_vertex[v]]) * normals[v].xyz);
}

// KHR_lights_punctual spot falloff: linear ramp in cos(theta), squared.
float spot_falloff(vec3 to_point) {
    float t = clamp(dot(frame.light_direction.xyz, to_point) * frame.falloff_scale + frame.falloff_offset, 0.0, 1.0);
    return t * t;
}

// Unshadowed direct irradiance at x with unit normal n (W/m^2, rgb).
vec3 direct_irradiance(vec3 x, vec3 n) {
    vec3 d = x - frame.light_position.xyz;
    float dist2 = max(dot(d, d), 1e-8);
    vec3 l = d * inversesqrt(dist2);
    return frame.light_radiance.rgb * spot_falloff(l) * max(dot(n, -l), 0.0) / dist2;
}

// One VPL's irradiance at x with unit normal n (the gather's, and what weighs an
// integrated in-between test, visibility.glsl).
// The same value as the CPU reference, arranged for speed: no normalised direction
// vector (both cosines come from dot products with d and one inverse square root), and
// VPLs behind the receiver's plane (n.d <= 0: half of them for a typical wall) skip the
// rest. Neighbouring vertices share a wall, so the branch is coherent across a SIMD
// group and really skips work. n.d <= 0 also covers |d| = 0, so there is no 0/0.
// intensity.w is the lobe's code w: e = max(0, a + b cos chi), a = (1 - w)/2, b = (1 + w)/2,
// so both lobes cost the same two multiply-adds and no branch.
// With the near field on, VPLs nearer than d_min (dist2 < frame.near_cut2) give nothing:
// their region is traced instead.
vec3 vpl_irradiance(vec3 x, vec3 n, vec3 p, vec3 omega, vec4 intensity, float d_min2) {
    vec3 d = p - x;
    float nd = dot(n, d);
    float dist2 = dot(d, d);
    if (nd <= 0.0 || dist2 < frame.near_cut2) return vec3(0.0);
    float inv = inversesqrt(dist2);
    float emission = max(0.0, (0.5 - 0.5 * intensity.w) - (0.5 + 0.5 * intensity.w) * dot(omega, d) * inv);
    return intensity.rgb * (nd * inv * emission / max(dist2, d_min2));
}
