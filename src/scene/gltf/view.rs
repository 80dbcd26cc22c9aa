//! The primary light and the camera: from the file's first usable ones, or placed from
//! the scene's bounds.

use std::f32::consts::FRAC_PI_4;

use glam::{Mat4, Vec3};
use gltf::json;
use json::extensions::scene::khr_lights_punctual::{Light as JsonLight, Type as LightType};
use json::validation::Checked;

use super::nodes::{node_label, Loader, Placed};
use super::Refused;
use super::{MAX_OUTER_CONE_DEG, POINT_INNER_CONE_DEG, POINT_OUTER_CONE_DEG};
use crate::scene::{Aabb, Camera, SpotLight};

impl<'a> Loader<'a> {
    fn light(&self, placed: &Placed) -> Result<&'a JsonLight, Refused> {
        let lights = self.root().extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref());
        let light = lights.and_then(|l| l.lights.get(placed.index));
        light.ok_or_else(|| {
            format!("node {} uses light {}, which does not exist", placed.node, placed.index).into()
        })
    }

    /// The first spot or point light (in node order), else a default one.
    pub(super) fn resolve_light(&mut self, bounds: &Aabb) -> Result<(SpotLight, String), Refused> {
        let mut chosen = None;
        let mut unused = 0;
        for placed in &self.lights {
            let light = self.light(placed)?;
            let usable = matches!(light.type_, Checked::Valid(LightType::Spot | LightType::Point));
            if light.type_ == Checked::Valid(LightType::Directional) {
                self.warnings.add("directional", || "directional lights are not supported: skipped".into());
            } else if !usable {
                // Named where the document is checked (check_scene::lights).
            } else if chosen.is_none() {
                chosen = Some(self.spot_from(placed, light, bounds));
            } else {
                unused += 1;
            }
        }
        if unused > 0 {
            self.warnings.add("more lights", || {
                format!("only the first light is used (the renderer has one primary light): {unused} more ignored")
            });
        }
        match chosen {
            Some((light, origin, notes)) => {
                for (kind, note) in notes {
                    self.warnings.add(kind, || note);
                }
                Ok((light, origin))
            }
            None => {
                self.warnings.add("no light", || {
                    "no spot or point light (KHR_lights_punctual): a default spot hangs under the top of the \
                     scene, pointing down"
                        .into()
                });
                Ok((default_light(bounds), "default".into()))
            }
        }
    }

    /// A spot from a glTF spot (cone clamped) or point light (see POINT_OUTER_CONE_DEG);
    /// candela are taken as W/sr. The third item is the warnings to give (kind, line).
    fn spot_from(
        &self,
        placed: &Placed,
        light: &JsonLight,
        bounds: &Aabb,
    ) -> (SpotLight, String, Vec<(&'static str, String)>) {
        let position = placed.world.transform_point3(Vec3::ZERO);
        let name = light.name.clone().unwrap_or_else(|| format!("light {}", placed.index));
        let to_center = (bounds.center() - position).try_normalize();
        let mut spot = SpotLight {
            position,
            direction: Vec3::NEG_Y,
            inner_cone: 0.0,
            outer_cone: std::f32::consts::FRAC_PI_4,
            // Out of range or infinite (1e39 in the JSON): warned about in check_scene.
            intensity: if light.intensity.is_finite() { light.intensity.max(0.0) } else { 0.0 },
            color: Vec3::from(light.color).max(Vec3::ZERO).min(Vec3::splat(f32::MAX)),
        };
        if light.type_ == Checked::Valid(LightType::Spot) {
            let (direction, singular) = self.spot_direction(placed, &name, to_center);
            spot.direction = direction;
            let mut notes: Vec<_> = singular.map(|n| ("singular light", n)).into_iter().collect();
            // A spot without its `spot` object has the extension's default cones.
            let (inner, outer) =
                light.spot.as_ref().map_or((0.0, FRAC_PI_4), |s| (s.inner_cone_angle, s.outer_cone_angle));
            let max = MAX_OUTER_CONE_DEG.to_radians();
            spot.outer_cone = outer.clamp(1e-3, max);
            spot.inner_cone = inner.clamp(0.0, spot.outer_cone);
            if outer > max {
                let note = format!(
                    "spot '{name}' has an outer cone wider than {MAX_OUTER_CONE_DEG}°: narrowed to it (the shadow \
                     map's limit)"
                );
                notes.push(("light note", note));
            }
            return (spot, format!("spot '{name}'"), notes);
        }
        // A point light's direction comes from the bounds, so its node's rotation and
        // scale do not matter.
        spot.direction = to_center.unwrap_or(Vec3::NEG_Y);
        spot.outer_cone = POINT_OUTER_CONE_DEG.to_radians();
        spot.inner_cone = POINT_INNER_CONE_DEG.to_radians();
        let note = format!(
            "point light '{name}' is drawn as a spot ({POINT_OUTER_CONE_DEG}° cone aimed at the scene's centre): \
             the renderer's primary light is a spot"
        );
        (spot, format!("point '{name}' as a spot"), vec![("light note", note)])
    }

    /// A spot's direction: its node's -Z; where the node's transform flattens that (a zero
    /// scale), toward the scene's centre, as a point light is aimed, with the warning to
    /// give. The file gives no direction to keep, and this one lights the scene.
    fn spot_direction(&self, placed: &Placed, name: &str, to_center: Option<Vec3>) -> (Vec3, Option<String>) {
        if let Some(direction) = world_direction(&placed.world, Vec3::NEG_Z) {
            return (direction, None);
        }
        let why = "no direction: it is aimed at the scene's centre instead";
        let note = self.singular_note(placed.node, &format!("spot '{name}'"), why);
        (to_center.unwrap_or(Vec3::NEG_Y), Some(note))
    }

    /// `node 4 'lamp' has a singular transform (…), so WHAT on it has WHY`: a light or
    /// camera whose node flattens the direction it is to take.
    fn singular_note(&self, node: usize, what: &str, why: &str) -> String {
        let who = self.root().nodes.get(node).map_or_else(|| format!("node {node}"), |n| node_label(node, n));
        format!("{who} has a singular transform (e.g. a zero scale), so {what} on it has {why}")
    }

    /// The first perspective camera (in node order), else one framed from the bounds.
    pub(super) fn resolve_camera(&mut self, bounds: &Aabb) -> Result<(Camera, String), Refused> {
        for placed in &self.cameras {
            let camera = self.root().cameras.get(placed.index);
            let camera = camera.ok_or_else(|| {
                format!("node {} uses camera {}, which does not exist", placed.node, placed.index)
            })?;
            let name = camera.name.clone().unwrap_or_else(|| format!("camera {}", placed.index));
            match (&camera.type_, &camera.perspective) {
                (Checked::Valid(json::camera::Type::Perspective), Some(p)) => {
                    let (axes, note) = self.camera_axes(placed, &name, bounds);
                    if let Some(note) = note {
                        self.warnings.add("singular camera", || note);
                    }
                    return Ok((
                        perspective_camera(p, &placed.world, axes, bounds),
                        format!("perspective '{name}'"),
                    ));
                }
                _ => self.warnings.add("orthographic", || {
                    format!("camera '{name}' is not a perspective camera: not supported, skipped")
                }),
            }
        }
        self.warnings
            .add("no camera", || "no perspective camera: one is framed from the scene's bounds".into());
        Ok((framed_camera(bounds), "framed".into()))
    }

    /// A camera's forward and up: its node's -Z and +Y. Where the node's transform
    /// flattens one (a zero scale), it looks at the scene's centre, or keeps +Y up, and
    /// says so (the second item): the file gives no direction to keep, and these show
    /// the scene.
    fn camera_axes(&self, placed: &Placed, name: &str, bounds: &Aabb) -> ((Vec3, Vec3), Option<String>) {
        let position = placed.world.transform_point3(Vec3::ZERO);
        let forward = world_direction(&placed.world, Vec3::NEG_Z);
        let up = world_direction(&placed.world, Vec3::Y);
        let lost = match (forward, up) {
            (Some(_), Some(_)) => None,
            (None, _) => Some("no view direction: it looks at the scene's centre instead"),
            (Some(_), None) => Some("no up direction: +Y is used instead"),
        };
        let note = lost.map(|why| self.singular_note(placed.node, &format!("camera '{name}'"), why));
        let toward_center = (bounds.center() - position).try_normalize();
        ((forward.or(toward_center).unwrap_or(Vec3::NEG_Z), up.unwrap_or(Vec3::Y)), note)
    }
}

/// `local`, a direction in a node's frame, in world space; `None` where the node's
/// transform flattens it to nothing (a zero scale), so no direction can be taken.
fn world_direction(world: &Mat4, local: Vec3) -> Option<Vec3> {
    world.transform_vector3(local).try_normalize()
}

/// A wider vertical field of view is replaced (glTF asks for less than π; at π the
/// projection is singular).
pub(super) const MAX_FOV_Y: f32 = 3.1;

/// A glTF perspective camera looks down its node's -Z with +Y up (`axes`: forward and
/// up, from [`Loader::camera_axes`]). The target is put where the view axis passes the
/// bounds' centre, so a camera aimed at the centre comes back as exactly the `Camera` it
/// was exported from.
fn perspective_camera(
    p: &json::camera::Perspective,
    world: &Mat4,
    (forward, mut up): (Vec3, Vec3),
    bounds: &Aabb,
) -> Camera {
    let position = world.transform_point3(Vec3::ZERO);
    if up.cross(forward).length_squared() < 1e-8 {
        up = forward.any_orthonormal_vector();
    }
    let along = (bounds.center() - position).dot(forward);
    let target = position + forward * if along > 1e-3 { along } else { 1.0 };
    let near = if p.znear.is_finite() && p.znear > 0.0 { p.znear } else { 0.05 };
    let reach = bounds.farthest_corner_distance(position) * 1.5;
    let far = p.zfar.filter(|&f| f.is_finite() && f > near).unwrap_or(reach.max(near * 2.0));
    let fov_y =
        if p.yfov.is_finite() && p.yfov > 0.0 && p.yfov < MAX_FOV_Y { p.yfov } else { 40f32.to_radians() };
    Camera { position, target, up, fov_y, near, far }
}

/// Half the bounds' diagonal, or 1 m for a point.
fn radius(bounds: &Aabb) -> f32 {
    let r = bounds.diagonal() * 0.5;
    if r.is_finite() && r > 0.0 {
        r
    } else {
        1.0
    }
}

/// From +Z (glTF's front) and a little above, far enough for the bounding sphere to fit
/// the 40° vertical field of view.
fn framed_camera(bounds: &Aabb) -> Camera {
    let fov_y = 40f32.to_radians();
    let r = radius(bounds);
    let distance = r / (fov_y * 0.5).sin();
    let position = bounds.center() + Vec3::new(0.0, 0.4, 1.0).normalize() * distance;
    Camera {
        position,
        target: bounds.center(),
        up: Vec3::Y,
        fov_y,
        near: distance * 0.01,
        far: distance + 2.0 * r,
    }
}

/// Like the built-in Cornell box's: under the top (or, for a flat scene, above it),
/// straight down, 40°/60° cones, and an intensity that scales with the squared drop so
/// the floor gets what the Cornell floor gets (6 W/sr from 1.9 m).
fn default_light(bounds: &Aabb) -> SpotLight {
    let size = bounds.max - bounds.min;
    let r = radius(bounds);
    let top = if size.y > 0.25 * r { bounds.max.y - 0.05 * size.y } else { bounds.max.y + r };
    let position = Vec3::new(bounds.center().x, top, bounds.center().z);
    let drop = (top - bounds.min.y).max(1e-3);
    SpotLight {
        position,
        direction: Vec3::NEG_Y,
        inner_cone: 40f32.to_radians(),
        outer_cone: 60f32.to_radians(),
        intensity: 6.0 * (drop / 1.9).powi(2),
        color: Vec3::ONE,
    }
}
