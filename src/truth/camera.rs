//! Primary rays that match the raster's projection exactly: the inverse of the camera's
//! Vulkan view-projection (y down, depth in [0, 1]), taken in f64.
use crate::scene::Camera;
use glam::{DMat4, DVec3, Vec3};

/// Pixel coordinates to world rays for one image size.
pub(super) struct CameraRays {
    clip_to_world: DMat4,
    width: f64,
    height: f64,
}

/// A primary ray: from the near plane, unit direction, ending at the far plane (the
/// raster clips to the same two planes).
#[derive(Clone, Copy, Debug)]
pub(super) struct PrimaryRay {
    pub(super) origin: Vec3,
    pub(super) dir: Vec3,
    pub(super) t_max: f32,
}

impl CameraRays {
    pub(super) fn new(camera: &Camera, width: u32, height: u32) -> CameraRays {
        let view_projection = camera.view_projection(width as f32 / height as f32);
        CameraRays {
            clip_to_world: view_projection.as_dmat4().inverse(),
            width: width as f64,
            height: height as f64,
        }
    }

    /// The ray through the continuous pixel position (`px`, `py`): pixel (x, y) covers
    /// [x, x + 1) × [y, y + 1), its centre at NDC ((x + ½)/w·2 − 1, (y + ½)/h·2 − 1).
    pub(super) fn ray(&self, px: f32, py: f32) -> PrimaryRay {
        let ndc_x = px as f64 / self.width * 2.0 - 1.0;
        let ndc_y = py as f64 / self.height * 2.0 - 1.0;
        let near = self.clip_to_world.project_point3(DVec3::new(ndc_x, ndc_y, 0.0));
        let far = self.clip_to_world.project_point3(DVec3::new(ndc_x, ndc_y, 1.0));
        let span = far - near;
        PrimaryRay { origin: near.as_vec3(), dir: span.normalize().as_vec3(), t_max: span.length() as f32 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4Swizzles;

    /// Where `world` lands in continuous pixel coordinates under the raster's transform.
    fn project(camera: &Camera, width: u32, height: u32, world: Vec3) -> (f32, f32) {
        let clip = camera.view_projection(width as f32 / height as f32) * world.extend(1.0);
        let ndc = clip.xy() / clip.w;
        ((ndc.x + 1.0) * 0.5 * width as f32, (ndc.y + 1.0) * 0.5 * height as f32)
    }

    #[test]
    fn a_point_on_a_ray_projects_back_to_its_pixel() {
        let camera = crate::scene::builtin("cornell").unwrap().camera;
        let (width, height) = (160, 90);
        let rays = CameraRays::new(&camera, width, height);
        for (x, y) in [(0, 0), (159, 0), (0, 89), (159, 89), (80, 45), (17, 63), (121, 8)] {
            for (jx, jy) in [(0.5, 0.5), (0.1, 0.9), (0.99, 0.01)] {
                let (px, py) = (x as f32 + jx, y as f32 + jy);
                let ray = rays.ray(px, py);
                for t in [0.0, 1.0, 3.9, 0.5 * ray.t_max] {
                    let (qx, qy) = project(&camera, width, height, ray.origin + ray.dir * t);
                    assert!((qx - px).abs() < 2e-3 && (qy - py).abs() < 2e-3, "({px}, {py}) -> ({qx}, {qy})");
                    assert_eq!((qx.floor() as u32, qy.floor() as u32), (x, y));
                }
            }
        }
    }

    #[test]
    fn rays_span_near_to_far_and_the_image_is_upright() {
        let camera = crate::scene::builtin("cornell").unwrap().camera;
        let rays = CameraRays::new(&camera, 160, 90);
        let centre = rays.ray(80.0, 45.0);
        let forward = (camera.target - camera.position).normalize();
        assert!((centre.dir - forward).length() < 1e-5, "{:?}", centre.dir);
        assert!((centre.origin - (camera.position + forward * camera.near)).length() < 1e-4);
        assert!((centre.t_max - (camera.far - camera.near)).abs() < 1e-3, "{}", centre.t_max);
        // +Y down in the image: the top row looks up, the left column looks left (-x).
        assert!(rays.ray(80.0, 0.0).dir.y > 0.0 && rays.ray(80.0, 90.0).dir.y < 0.0);
        assert!(rays.ray(0.0, 45.0).dir.x < 0.0);
    }
}
