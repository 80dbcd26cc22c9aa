//! Scenes: geometry, materials, the primary light and the camera.
//!
//! Everything here is plain data with no Vulkan in it. The renderer uploads a [`Scene`]
//! as structure-of-arrays storage buffers (positions, normals, albedo), which is why the
//! mesh keeps one `Vec` per attribute rather than an array of vertex structs.
//!
//! Conventions: right-handed, +Y up, metres. Angles are radians.

pub mod bvh;
pub mod cornell;
pub mod export;
pub mod gltf;
pub mod material;
pub mod raycast;
pub mod refine;

use glam::{Mat4, Vec2, Vec3};

/// Axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    /// The smallest box that holds every point (an empty iterator gives an inverted box).
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points
            .into_iter()
            .fold(Aabb { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) }, |b, p| {
                Aabb { min: b.min.min(p), max: b.max.max(p) }
            })
    }
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
    pub fn diagonal(&self) -> f32 {
        (self.max - self.min).length()
    }
    /// The eight corners, in no particular order.
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(b.x, b.y, b.z),
        ]
    }
    /// Distance from `p` to the farthest corner: the default VPL reach (docs/rendering.md).
    pub fn farthest_corner_distance(&self, p: Vec3) -> f32 {
        self.corners().iter().map(|c| c.distance(p)).fold(0.0, f32::max)
    }
}

/// An indexed triangle mesh, structure of arrays: vertex `i` is
/// (`positions[i]`, `normals[i]`, `albedo[i]`). Triangles are counter-clockwise seen
/// from the side the normal points to.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// Linear RGB diffuse reflectance in [0, 1] (multiplied by the texture, if any).
    pub albedo: Vec<Vec3>,
    pub indices: Vec<u32>,
    /// Texture coordinates: empty, or one per vertex.
    pub uvs: Vec<Vec2>,
    /// Base-colour texture per vertex: empty, or one per vertex, an index into
    /// `Scene::textures` or [`NO_TEXTURE`].
    pub texture: Vec<u32>,
}

/// `Mesh::texture` of a vertex without a texture.
pub const NO_TEXTURE: u32 = u32::MAX;

/// A decoded base-colour texture: RGBA8, sRGB-encoded, row-major from the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    pub name: String,
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl Mesh {
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(self.positions.iter().copied())
    }
    /// The three vertex indices of triangle `t`.
    pub fn triangle(&self, t: usize) -> [u32; 3] {
        [self.indices[3 * t], self.indices[3 * t + 1], self.indices[3 * t + 2]]
    }
}

/// The primary light: a spot, with glTF KHR_lights_punctual semantics. `intensity` is
/// radiant intensity in W/sr on the axis (no luminous-efficacy factor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLight {
    pub position: Vec3,
    /// Unit vector along the cone axis.
    pub direction: Vec3,
    /// Half angle where the falloff starts (radians).
    pub inner_cone: f32,
    /// Half angle where the light reaches zero (radians), < π/2.
    pub outer_cone: f32,
    pub intensity: f32,
    /// Linear RGB colour, multiplied by `intensity`.
    pub color: Vec3,
}

impl SpotLight {
    /// KHR_lights_punctual's reference angular falloff: a linear ramp in cos θ between
    /// the outer and the inner cone, squared. `to_point` is the unit vector from the
    /// light to the lit point.
    pub fn angular_falloff(&self, to_point: Vec3) -> f32 {
        let (scale, offset) = self.cone_scale_offset();
        let t = (self.direction.dot(to_point) * scale + offset).clamp(0.0, 1.0);
        t * t
    }
    /// `(scale, offset)` such that the ramp is `cos θ · scale + offset` (the shader form).
    pub fn cone_scale_offset(&self) -> (f32, f32) {
        let scale = 1.0 / (self.inner_cone.cos() - self.outer_cone.cos()).max(1e-3);
        (scale, -self.outer_cone.cos() * scale)
    }
}

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Vertical field of view (radians).
    pub fov_y: f32,
    pub near: f32,
    pub far: f32,
}

impl Camera {
    pub fn view(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.position, self.target, self.up.normalize())
    }
    /// Vulkan clip space: depth in [0, 1] and +Y down, so the image is not upside down.
    pub fn projection(&self, aspect: f32) -> Mat4 {
        vulkan_perspective(self.fov_y, aspect, self.near, self.far)
    }
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        self.projection(aspect) * self.view()
    }
}

/// A right-handed perspective projection into Vulkan's clip space (y down, z in [0, 1]).
pub fn vulkan_perspective(fov_y: f32, aspect: f32, near: f32, far: f32) -> Mat4 {
    glam::camera::rh::proj::vulkan::perspective(fov_y, aspect, near, far)
}

/// A named object: a contiguous range of triangles and of the vertices they use.
/// `Mesh::positions` are world space at rest; `transform` moves the object from there
/// (identity at rest), which is how objects move between frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    /// Range into `Mesh::indices / 3`.
    pub first_triangle: usize,
    pub triangle_count: usize,
    /// Range into the vertex arrays; the object's triangles use only these vertices.
    pub first_vertex: usize,
    pub vertex_count: usize,
    pub transform: Mat4,
}

/// Everything a frame needs to know about the world.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub mesh: Mesh,
    pub objects: Vec<Object>,
    pub light: SpotLight,
    pub camera: Camera,
    pub textures: Vec<Texture>,
}

impl Scene {
    /// World positions with every object's transform applied (rest pose: the mesh's).
    pub fn world_positions(&self) -> Vec<Vec3> {
        let mut out = self.mesh.positions.clone();
        for o in self.objects.iter().filter(|o| o.transform != Mat4::IDENTITY) {
            for p in &mut out[o.first_vertex..o.first_vertex + o.vertex_count] {
                *p = o.transform.transform_point3(*p);
            }
        }
        out
    }
    /// World normals with every object's transform applied.
    pub fn world_normals(&self) -> Vec<Vec3> {
        let mut out = self.mesh.normals.clone();
        for o in self.objects.iter().filter(|o| o.transform != Mat4::IDENTITY) {
            let m = o.transform.inverse().transpose();
            for n in &mut out[o.first_vertex..o.first_vertex + o.vertex_count] {
                *n = m.transform_vector3(*n).normalize();
            }
        }
        out
    }
    pub fn bounds(&self) -> Aabb {
        self.mesh.bounds()
    }
    pub fn object(&self, name: &str) -> Option<&Object> {
        self.objects.iter().find(|o| o.name == name)
    }
}

/// The largest scene this renderer accepts: 10,000 km corner to corner, and no light or
/// camera farther than that from the scene's centre. Past it, f32 positions are coarser
/// than a millimetre-scale feature can stand (f32 has 24 bits: at 1e7 m a step is about
/// 1 m), the wave's reach and the shadow maps' depth ranges lose every digit that matters,
/// and at about 1e19 m squared distances overflow to infinity. A scene is refused past
/// this, with one line, instead of producing NaNs or panicking somewhere downstream.
pub const MAX_SCENE_EXTENT_M: f32 = 1e7;

/// The smallest scene: 1 mm corner to corner. Below it the shadow maps' frusta, fitted to
/// the bounds, shrink towards zero width (the fuzzer found a 1e-38 m floor under a light
/// 2 m away, whose maps' projections overflowed to infinity); scale such a scene up.
pub const MIN_SCENE_EXTENT_M: f32 = 1e-3;

/// How far the light and the camera may be from the scene's centre, in scene extents:
/// 100,000 (a 1 m scene lit from 100 km away). Farther, the scene is a speck in every
/// frustum, and depth precision is gone long before f32 runs out.
pub const MAX_DISTANCE_IN_EXTENTS: f32 = 1e5;

/// Why [`Scene::check`] refused a scene. Each message is one line that says what to fix.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SceneError {
    #[error("scene '{0}' has no triangles to draw")]
    Empty(String),
    #[error("scene '{scene}': vertex {vertex} has a position that is not finite ({position})")]
    NonFinitePosition { scene: String, vertex: usize, position: Vec3 },
    #[error("scene '{scene}' spans {extent:e} m corner to corner, over the limit of {MAX_SCENE_EXTENT_M:e} m that f32 depth can resolve: scale or move it")]
    TooLarge { scene: String, extent: f32 },
    #[error("scene '{scene}' spans {extent:e} m corner to corner, under the {MIN_SCENE_EXTENT_M:e} m the shadow maps can frame: scale it up")]
    TooSmall { scene: String, extent: f32 },
    #[error("scene '{scene}': {what} is not usable ({why})")]
    Placement { scene: String, what: &'static str, why: String },
    #[error("scene '{scene}': triangle {triangle} uses vertex {index}, but there are only {count} vertices")]
    DanglingIndex { scene: String, triangle: usize, index: u32, count: usize },
}

impl Scene {
    /// Everything the renderer relies on that a file could break: finite positions inside
    /// [`MAX_SCENE_EXTENT_M`], indices in range, and a light and camera that are finite,
    /// near the scene and well-formed. The loader enforces the same limits with messages
    /// that name the node; this is the renderer's own guard (built-in scenes, library
    /// users, scenes edited in memory), so a bad scene is an error, never a panic.
    pub fn check(&self) -> Result<(), SceneError> {
        let scene = || self.name.clone();
        if self.mesh.triangle_count() == 0 {
            return Err(SceneError::Empty(scene()));
        }
        if let Some((vertex, &position)) =
            self.mesh.positions.iter().enumerate().find(|(_, p)| !p.is_finite())
        {
            return Err(SceneError::NonFinitePosition { scene: scene(), vertex, position });
        }
        let count = self.mesh.vertex_count();
        if let Some((k, &index)) = self.mesh.indices.iter().enumerate().find(|(_, &i)| i as usize >= count) {
            return Err(SceneError::DanglingIndex { scene: scene(), triangle: k / 3, index, count });
        }
        let bounds = self.bounds();
        let extent = bounds.diagonal();
        if !extent.is_finite() || extent > MAX_SCENE_EXTENT_M {
            return Err(SceneError::TooLarge { scene: scene(), extent });
        }
        if extent < MIN_SCENE_EXTENT_M {
            return Err(SceneError::TooSmall { scene: scene(), extent });
        }
        self.check_pose(&bounds, &self.light, &self.camera)
    }

    /// The light and camera checks of [`Scene::check`], for a pose they may be moved to
    /// (the viewer's script checks each `light-pos` before it runs); `bounds` are the
    /// scene's.
    pub fn check_pose(&self, bounds: &Aabb, light: &SpotLight, camera: &Camera) -> Result<(), SceneError> {
        let placement = |what, why: String| SceneError::Placement { scene: self.name.clone(), what, why };
        let limit = MAX_SCENE_EXTENT_M.min(MAX_DISTANCE_IN_EXTENTS * bounds.diagonal());
        let near = Near { center: bounds.center(), limit };
        check_light(light, &near).map_err(|why| placement("the light", why))?;
        check_camera(camera, &near).map_err(|why| placement("the camera", why))
    }
}

/// How near the light and the camera must be: within `limit` of the scene's `center`
/// ([`MAX_SCENE_EXTENT_M`], or [`MAX_DISTANCE_IN_EXTENTS`] scene extents if that is less).
struct Near {
    center: Vec3,
    limit: f32,
}

impl Near {
    fn check(&self, p: Vec3, what: &str) -> Result<(), String> {
        if !p.is_finite() {
            return Err(format!("its {what} {p} is not finite"));
        }
        let distance = p.distance(self.center);
        if !distance.is_finite() || distance > self.limit {
            return Err(format!(
                "its {what} is {distance:e} m from the scene, over the limit of {:e} m ({MAX_DISTANCE_IN_EXTENTS:e} scene extents, at most {MAX_SCENE_EXTENT_M:e} m)",
                self.limit
            ));
        }
        Ok(())
    }
}

fn check_light(light: &SpotLight, near: &Near) -> Result<(), String> {
    near.check(light.position, "position")?;
    if !light.direction.is_finite() || (light.direction.length() - 1.0).abs() > 1e-3 {
        return Err(format!("its direction {} is not a unit vector", light.direction));
    }
    let cones_ok = light.inner_cone >= 0.0
        && light.inner_cone <= light.outer_cone
        && light.outer_cone > 0.0
        && light.outer_cone < std::f32::consts::FRAC_PI_2;
    if !cones_ok {
        return Err(format!(
            "its cones (inner {}, outer {} rad) must satisfy 0 <= inner <= outer < pi/2",
            light.inner_cone, light.outer_cone
        ));
    }
    let power_ok = light.intensity.is_finite() && light.intensity >= 0.0;
    if !(power_ok && light.color.is_finite() && light.color.min_element() >= 0.0) {
        return Err(format!(
            "its intensity {} and colour {} must be finite and >= 0",
            light.intensity, light.color
        ));
    }
    // Each is finite, but the lighting multiplies them (and then by 1/d² and the VPLs'
    // sums): past this, f32 sums overflow to inf and a channel turns black or NaN.
    let radiant = light.intensity * light.color.max_element();
    if radiant.is_nan() || radiant > MAX_RADIANT_INTENSITY {
        return Err(format!(
            "its intensity × colour ({radiant:e} W/sr) is over {MAX_RADIANT_INTENSITY:e} W/sr, past what the \
             lighting's f32 sums hold: lower the intensity"
        ));
    }
    Ok(())
}

/// The brightest spot a scene may hold (W/sr, intensity × the colour's largest channel).
pub const MAX_RADIANT_INTENSITY: f32 = 1e20;

fn check_camera(camera: &Camera, near: &Near) -> Result<(), String> {
    near.check(camera.position, "position")?;
    near.check(camera.target, "target")?;
    let forward = camera.target - camera.position;
    if forward.length_squared() == 0.0
        || !camera.up.is_finite()
        || forward.cross(camera.up).length_squared() == 0.0
    {
        return Err("its position, target and up do not span a view".into());
    }
    if !(camera.fov_y > 0.0 && camera.fov_y < std::f32::consts::PI) {
        return Err(format!("its vertical field of view {} rad must be in (0, pi)", camera.fov_y));
    }
    if !(camera.near > 0.0 && camera.far > camera.near && camera.far.is_finite()) {
        return Err(format!("its depth range {}..{} must satisfy 0 < near < far", camera.near, camera.far));
    }
    Ok(())
}

/// The built-in scenes, by the name the command line uses.
pub const BUILTIN_SCENES: &[&str] = &["cornell", "cornell-dense", "cornell-textured"];

/// Builds a built-in scene by name, or `None` for an unknown name.
pub fn builtin(name: &str) -> Option<Scene> {
    match name {
        "cornell" => Some(cornell::cornell(cornell::Density::Default)),
        "cornell-dense" => Some(cornell::cornell(cornell::Density::Dense)),
        "cornell-textured" => Some(cornell::cornell_textured()),
        _ => None,
    }
}
