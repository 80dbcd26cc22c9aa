// Shared declarations: the frame uniforms and the scene's structure-of-arrays buffers.
// Every stage that includes this sees the same set-0 layout (src/lightwave/shading.rs).

const float PI = 3.14159265358979;

// Modes (FrameUniforms.counts.z)
const uint MODE_DIRECT = 0u;
const uint MODE_INDIRECT = 1u;

layout(std140, set = 0, binding = 0) uniform FrameUniforms {
    mat4 view_proj;        // camera, Vulkan clip space
    mat4 light_view_proj;  // the direct shadow map's projection
    vec4 light_position;   // xyz
    vec4 light_direction;  // xyz, unit cone axis
    vec4 light_radiance;   // rgb = intensity (W/sr) * colour
    vec4 cone;             // x = falloff scale, y = falloff offset
    vec4 shadow;           // xy = one texel of the direct shadow map (uv), z = normal offset (m)
    uvec4 counts;          // x = vertices, y = VPLs, z = mode, w = direct per vertex (1) or per fragment (0)
    vec4 gather;           // x = d_min^2, y = squared distance under which a VPL gives nothing (the
                           // near field's; 0 = none), z = weight of a near sample (1/rays; 0 = off)
    uvec4 shadows;         // x = visibility method (0 none, 1 accurate, 2 integrated), y = indirect maps, z = steps S, w = clustered
    vec4 indirect_size;    // xy = indirect shadow-map size in texels, z = 1: a test outside a map counts as lit
    uvec4 clusters;        // x = number of visibility clusters
} frame;

const uint VIS_NONE = 0u;
const uint VIS_ACCURATE = 1u;
const uint VIS_INTEGRATED = 2u;

// One vec4 per vertex and attribute: a thread reading vertex i touches 16 contiguous
// bytes, so a warp's loads coalesce.
layout(std430, set = 0, binding = 1) readonly buffer Positions { vec4 positions[]; };
layout(std430, set = 0, binding = 2) readonly buffer Normals { vec4 normals[]; };
layout(std430, set = 0, binding = 3) readonly buffer Albedo { vec4 albedo[]; };

// Objects move by their transform (rest pose = identity): positions and normals stay as
// uploaded, and a vertex finds its object's matrix through its object index. Moving an
// object rewrites one mat4, not the scene.
layout(std430, set = 0, binding = 11) readonly buffer ObjectOfVertex { uint object_of_vertex[]; };
layout(std430, set = 0, binding = 12) readonly buffer ObjectTransforms { mat4 object_transforms[]; };

vec3 world_position(uint v) {
    return (object_transforms[object_of_vertex[v]] * vec4(positions[v].xyz, 1.0)).xyz;
}

// Transforms are rigid or uniformly scaled, so mat3(M) keeps normals perpendicular.
vec3 world_normal(uint v) {
    return normalize(mat3(object_transforms[object_of_vertex[v]]) * normals[v].xyz);
}

// KHR_lights_punctual spot falloff: linear ramp in cos(theta), squared.
float spot_falloff(vec3 to_point) {
    float t = clamp(dot(frame.light_direction.xyz, to_point) * frame.cone.x + frame.cone.y, 0.0, 1.0);
    return t * t;
}

// Unshadowed direct irradiance at x with unit normal n (W/m^2, rgb).
vec3 direct_irradiance(vec3 x, vec3 n) {
    vec3 d = x - frame.light_position.xyz;
    float dist2 = max(dot(d, d), 1e-8);
    vec3 l = d * inversesqrt(dist2);
    return frame.light_radiance.rgb * spot_falloff(l) * max(dot(n, -l), 0.0) / dist2;
}
