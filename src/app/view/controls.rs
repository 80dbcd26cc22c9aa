//! What the mouse and keys do to the scene: the fly camera, the light (moved and aimed),
//! and picking and dragging objects. Pure math on [`Scene`] values, so it is tested
//! without a window.
use crate::scene::{raycast, Camera, Scene, SpotLight};
use glam::{Mat4, Vec3};

/// Radians of turn per pixel of mouse movement (look and aim).
const TURN_PER_PIXEL: f32 = 0.004;
/// Radians per second of aiming with the keys.
const AIM_PER_SECOND: f32 = 0.8;
/// Pitch stays off the poles, so "up" stays defined.
const MAX_PITCH: f32 = 1.54;

/// A camera that flies: a position and a heading (yaw about +Y, pitch above the horizon).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlyCamera {
    pub position: Vec3,
    pub yaw: f32,
    pub pitch: f32,
    /// Metres per second.
    pub speed: f32,
}

impl FlyCamera {
    /// The heading of `camera` (yaw 0 looks down −Z); the speed crosses a quarter of the
    /// scene a second.
    pub fn from_camera(camera: &Camera, scene_diagonal: f32) -> FlyCamera {
        let f = (camera.target - camera.position).normalize_or(Vec3::NEG_Z);
        FlyCamera {
            position: camera.position,
            yaw: f.x.atan2(-f.z),
            pitch: f.y.clamp(-1.0, 1.0).asin(),
            speed: (0.25 * scene_diagonal).max(0.1),
        }
    }

    pub fn forward(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Vec3::new(cp * sy, sp, -cp * cy)
    }

    /// Right along the ground (never tilted, so strafing stays level).
    pub fn right(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        Vec3::new(cy, 0.0, sy)
    }

    /// Writes position and target into `camera` (fov, near, far stay).
    pub fn apply(&self, camera: &mut Camera) {
        camera.position = self.position;
        camera.target = self.position + self.forward();
        camera.up = Vec3::Y;
    }

    /// Moves by `local` (x right, y up, z forward) units of `speed · seconds`.
    pub fn fly(&mut self, local: Vec3, seconds: f32) {
        let step = self.speed * seconds;
        self.position += (self.right() * local.x + Vec3::Y * local.y + self.forward() * local.z) * step;
    }

    /// Turns by a mouse movement of (dx, dy) pixels (right and down are positive).
    pub fn look(&mut self, dx: f32, dy: f32) {
        self.yaw += dx * TURN_PER_PIXEL;
        self.pitch = (self.pitch - dy * TURN_PER_PIXEL).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// One scroll notch up makes flying 20% faster; down, slower.
    pub fn scroll(&mut self, notches: f32) {
        self.speed = (self.speed * 1.2f32.powf(notches)).clamp(1e-3, 1e3);
    }
}

/// The camera's right and up vectors and the world size of one pixel at `depth` in
/// front of it, on a `height`-pixel-tall screen: what turns a drag into a motion.
fn view_plane(camera: &Camera, height: u32, depth: f32) -> (Vec3, Vec3, f32) {
    let forward = (camera.target - camera.position).normalize_or(Vec3::NEG_Z);
    let right = forward.cross(camera.up).normalize_or(Vec3::X);
    let up = right.cross(forward);
    let per_pixel = 2.0 * depth.max(1e-3) * (camera.fov_y * 0.5).tan() / height.max(1) as f32;
    (right, up, per_pixel)
}

/// The world motion of a drag of (dx, dy) pixels of something `depth` in front of the
/// camera, in the view plane: it follows the mouse.
pub fn drag_motion(camera: &Camera, height: u32, depth: f32, dx: f32, dy: f32) -> Vec3 {
    let (right, up, per_pixel) = view_plane(camera, height, depth);
    (right * dx - up * dy) * per_pixel
}

/// The distance of `p` in front of the camera (along its view direction).
pub fn depth_of(camera: &Camera, p: Vec3) -> f32 {
    let forward = (camera.target - camera.position).normalize_or(Vec3::NEG_Z);
    (p - camera.position).dot(forward)
}

/// Aims the light: `d_azimuth` turns its axis about +Y, `d_tilt` away from straight
/// down (kept within (0, π) so the axis never flips over).
pub fn aim_light(light: &mut SpotLight, d_azimuth: f32, d_tilt: f32) {
    let dir = light.direction.normalize_or(Vec3::NEG_Y);
    let tilt = ((-dir.y).clamp(-1.0, 1.0).acos() + d_tilt).clamp(1e-3, std::f32::consts::PI - 1e-3);
    let azimuth = dir.z.atan2(dir.x) + d_azimuth;
    let (st, ct) = tilt.sin_cos();
    light.direction = Vec3::new(st * azimuth.cos(), -ct, st * azimuth.sin());
}

/// Aiming by a mouse drag of (dx, dy) pixels.
pub fn aim_light_by_drag(light: &mut SpotLight, dx: f32, dy: f32) {
    aim_light(light, dx * TURN_PER_PIXEL, dy * TURN_PER_PIXEL);
}

/// Aiming with the keys held for `seconds`: `azimuth` and `tilt` are −1, 0 or 1.
pub fn aim_light_by_keys(light: &mut SpotLight, azimuth: f32, tilt: f32, seconds: f32) {
    aim_light(light, azimuth * AIM_PER_SECOND * seconds, tilt * AIM_PER_SECOND * seconds);
}

/// The camera ray through pixel (x, y) of a `width`×`height` screen.
pub fn pixel_ray(camera: &Camera, width: u32, height: u32, x: f32, y: f32) -> (Vec3, Vec3) {
    let aspect = width.max(1) as f32 / height.max(1) as f32;
    let inverse = camera.view_projection(aspect).inverse();
    let ndc_x = x / width.max(1) as f32 * 2.0 - 1.0;
    let ndc_y = y / height.max(1) as f32 * 2.0 - 1.0;
    let far = inverse.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
    (camera.position, (far - camera.position).normalize_or(Vec3::NEG_Z))
}

/// The object the ray hits first, with where it hits (objects where they are now).
pub fn pick(scene: &Scene, origin: Vec3, dir: Vec3) -> Option<(usize, Vec3)> {
    let world = scene.world_positions();
    let triangle = |t: usize| scene.mesh.triangle(t).map(|i| world[i as usize]);
    let hit = (0..scene.mesh.triangle_count())
        .filter_map(|t| raycast::ray_triangle(origin, dir, triangle(t), 1e-5, f32::INFINITY).map(|d| (t, d)))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let object = scene
        .objects
        .iter()
        .position(|o| (o.first_triangle..o.first_triangle + o.triangle_count).contains(&hit.0))?;
    Some((object, origin + dir * hit.1))
}

/// Moves object `index` by `delta` (world space, after its current transform).
pub fn move_object(scene: &mut Scene, index: usize, delta: Vec3) {
    let object = &mut scene.objects[index];
    object.transform = Mat4::from_translation(delta) * object.transform;
}

/// The keys held right now, as the axes they drive.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HeldAxes {
    /// Camera: x right (D − A), y up (E − Q), z forward (W − S).
    pub fly: Vec3,
    /// Light position: x (→ − ←), y (PgUp − PgDn), z (↓ − ↑: towards the camera).
    pub light: Vec3,
    /// Light aim: x azimuth (L − J), y tilt (K − I).
    pub aim: (f32, f32),
}

impl HeldAxes {
    pub fn any(&self) -> bool {
        *self != HeldAxes::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::builtin;

    #[test]
    fn the_fly_camera_starts_where_the_scene_camera_looks() {
        let scene = builtin("cornell").unwrap();
        let fly = FlyCamera::from_camera(&scene.camera, scene.bounds().diagonal());
        let expected = (scene.camera.target - scene.camera.position).normalize();
        assert!(fly.forward().distance(expected) < 1e-5);
        let mut camera = scene.camera;
        fly.apply(&mut camera);
        assert!(camera.view().abs_diff_eq(scene.camera.view(), 1e-5));
    }

    #[test]
    fn flying_forward_and_looking_right_move_as_named() {
        let scene = builtin("cornell").unwrap();
        let mut fly = FlyCamera::from_camera(&scene.camera, 4.0);
        let start = fly.position;
        fly.fly(Vec3::Z, 1.0);
        assert!((fly.position - start).normalize().distance(Vec3::NEG_Z) < 1e-5);
        fly.look(100.0, 0.0);
        assert!(fly.forward().x > 0.0, "turning right looks towards +X");
        fly.look(0.0, 1e6);
        assert!(fly.pitch >= -MAX_PITCH);
    }

    #[test]
    fn a_drag_follows_the_mouse_in_the_view_plane() {
        let scene = builtin("cornell").unwrap();
        let cam = scene.camera;
        let right = drag_motion(&cam, 180, 3.9, 10.0, 0.0);
        let up = drag_motion(&cam, 180, 3.9, 0.0, -10.0);
        assert!(right.x > 0.0 && right.y.abs() < 1e-6 && right.z.abs() < 1e-6);
        assert!(up.y > 0.0 && up.x.abs() < 1e-6);
        // 180 pixels at depth 3.9 with a 40° field of view span 2·3.9·tan 20°.
        let full = drag_motion(&cam, 180, 3.9, 0.0, 180.0).length();
        assert!((full - 2.0 * 3.9 * 20f32.to_radians().tan()).abs() < 1e-4);
    }

    #[test]
    fn aiming_tilts_and_turns_the_axis_without_flipping() {
        let mut light = builtin("cornell").unwrap().light;
        aim_light(&mut light, 0.0, 0.5);
        assert!((light.direction.y + 0.5f32.cos()).abs() < 1e-5 && light.direction.x > 0.0);
        aim_light(&mut light, std::f32::consts::FRAC_PI_2, 0.0);
        assert!(light.direction.z > 0.0 && light.direction.x.abs() < 1e-5);
        aim_light(&mut light, 0.0, 10.0);
        assert!(light.direction.y < 1.0 && (light.direction.length() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn picking_finds_the_box_in_the_middle_of_its_pixels() {
        let scene = builtin("cornell").unwrap();
        let tall = scene.objects.iter().position(|o| o.name == "tall-box").unwrap();
        // The tall box stands at (-0.33, 0.6, -0.3): aim straight at its centre.
        let origin = scene.camera.position;
        let dir = (Vec3::new(-0.33, 0.6, -0.3) - origin).normalize();
        let (object, at) = pick(&scene, origin, dir).unwrap();
        assert_eq!(object, tall);
        let mut moved = scene.clone();
        move_object(&mut moved, tall, Vec3::new(0.0, 0.0, 5.0));
        assert_ne!(pick(&moved, origin, dir).map(|p| p.0), Some(tall), "the box moved out of the ray");
        assert!(at.z > -0.3, "the hit is on the box's near side");
    }

    #[test]
    fn the_centre_pixel_ray_is_the_view_direction() {
        let cam = builtin("cornell").unwrap().camera;
        let (_, dir) = pixel_ray(&cam, 320, 180, 160.0, 90.0);
        assert!(dir.distance((cam.target - cam.position).normalize()) < 1e-4);
    }
}
