//! The specification's rules on the scene (the document's other rules are in
//! `check.rs`, which calls these): the node graph is a
//! set of trees, transforms are rotations, scales and translations, and cameras,
//! lights, materials, samplers and images hold values in their ranges. Each rule broken
//! is warned about, naming the object and the property, and says what is done instead.

use gltf::json;
use json::extensions::scene::khr_lights_punctual::Type as LightType;
use json::validation::Checked;

use super::container::data_uri_mime;
use super::Refused;
use super::{label, Warnings};

/// How far from 1 the length of a unit quaternion may be: the Khronos glTF-Validator's
/// tolerance, so that what it accepts (exporters round to a few digits) is silent here.
const UNIT_QUATERNION_TOLERANCE: f32 = 0.00769;

/// Parents, loops and scene roots; matrices that are no TRS; rotations of other lengths.
pub(super) fn graph(root: &json::Root, warnings: &mut Warnings) {
    let count = root.nodes.len();
    let node = |i: usize| label("node", i, &root.nodes[i].name);
    let mut parents = vec![Vec::new(); count];
    for (i, n) in root.nodes.iter().enumerate() {
        for child in n.children.iter().flatten() {
            parents[child.value()].push(i);
        }
    }
    if let Some((c, p)) = parents.iter().enumerate().find(|(_, p)| p.len() > 1) {
        let list: Vec<String> = p.iter().map(|&i| i.to_string()).collect();
        warnings.add("two parents", || {
            format!(
                "{} has {} parents (nodes {}), so the node graph is not a tree (glTF requires one): it is drawn \
                 once, under the first reached",
                node(c),
                p.len(),
                list.join(", ")
            )
        });
    }
    if let Some(n) = first_in_a_loop(root) {
        warnings.add("loop", || {
            format!(
                "{} is its own ancestor, a loop, so the node graph is not a tree (glTF requires one): each node is \
                 drawn once",
                node(n)
            )
        });
    }
    for (s, scene) in root.scenes.iter().enumerate() {
        // A set, not a search of the roots before each: a file may list many.
        let mut seen = std::collections::HashSet::new();
        for n in scene.nodes.iter().map(|n| n.value()) {
            if let Some(&p) = parents[n].first() {
                warnings.add("non-root", || {
                    format!(
                        "scene {s} lists {} as a root, but it is a child of node {p} (glTF forbids it): it is drawn \
                         once, where it is reached first",
                        node(n)
                    )
                });
            }
            if !seen.insert(n) {
                warnings.add("root twice", || format!("scene {s} lists {} twice: it is drawn once", node(n)));
            }
        }
    }
    for (i, n) in root.nodes.iter().enumerate() {
        if let Some(m) = n.matrix {
            if n.translation.is_some() || n.rotation.is_some() || n.scale.is_some() {
                warnings.add("matrix and trs", || {
                    format!(
                        "{} has both a matrix and translation, rotation or scale (glTF allows one or the other): \
                         the matrix is used",
                        node(i)
                    )
                });
            }
            let last = [m[3], m[7], m[11], m[15]];
            if last != [0.0, 0.0, 0.0, 1.0] {
                warnings.add("projective", || {
                    format!(
                        "the matrix of {} has a last row of ({}, {}, {}, {}), not (0, 0, 0, 1), so it is no rotation, \
                         scale and translation (glTF requires one): the last row is ignored",
                        node(i),
                        last[0],
                        last[1],
                        last[2],
                        last[3]
                    )
                });
            }
        }
        if let Some(q) = n.rotation.as_ref().map(|q| q.0) {
            let length = q.iter().map(|v| v * v).sum::<f32>().sqrt();
            if length > 0.0 && length.is_finite() && (length - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
                warnings.add("rotation length", || {
                    format!(
                        "the rotation quaternion of {} has length {length} (glTF requires unit length): it is \
                         normalised",
                        node(i)
                    )
                });
            }
        }
    }
}

/// A node that is its own ancestor, if any (a depth-first search over every node).
fn first_in_a_loop(root: &json::Root) -> Option<usize> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        Open,
        Done,
    }
    let mut marks = vec![Mark::New; root.nodes.len()];
    for start in 0..root.nodes.len() {
        if marks[start] != Mark::New {
            continue;
        }
        // (node, how many of its children are done)
        let mut stack = vec![(start, 0usize)];
        marks[start] = Mark::Open;
        while let Some((n, k)) = stack.pop() {
            let children = root.nodes[n].children.as_deref().unwrap_or_default();
            match children.get(k).map(|c| c.value()) {
                None => marks[n] = Mark::Done,
                Some(c) => {
                    stack.push((n, k + 1));
                    match marks[c] {
                        Mark::Open => return Some(c),
                        Mark::New => {
                            marks[c] = Mark::Open;
                            stack.push((c, 0));
                        }
                        Mark::Done => {}
                    }
                }
            }
        }
    }
    None
}

/// Perspective fields out of range are substituted where the camera is used (see
/// `view::perspective_camera`); the aspect ratio is never used (the picture's is).
pub(super) fn cameras(root: &json::Root, warnings: &mut Warnings) {
    use json::camera::Type;
    for (i, camera) in root.cameras.iter().enumerate() {
        let who = label("camera", i, &camera.name);
        match (camera.type_, &camera.perspective, &camera.orthographic) {
            (Checked::Invalid, _, _) => warnings.add("camera type", || {
                format!("{who} has an unknown type (glTF knows perspective and orthographic): skipped")
            }),
            (Checked::Valid(Type::Perspective), None, _) => warnings.add("camera properties", || {
                format!("{who} has type perspective but no perspective properties (glTF requires them): skipped")
            }),
            (Checked::Valid(Type::Orthographic), _, None) => warnings.add("camera properties", || {
                format!("{who} has type orthographic but no orthographic properties (glTF requires them): skipped")
            }),
            _ => {}
        }
        if camera.perspective.is_some() && camera.orthographic.is_some() {
            warnings.add("camera both", || {
                format!("{who} has both perspective and orthographic properties (glTF allows one): its type decides")
            });
        }
        if let Some(o) = &camera.orthographic {
            if o.xmag == 0.0 || o.ymag == 0.0 || !(o.znear >= 0.0 && o.zfar > o.znear) {
                warnings.add("orthographic values", || {
                    format!(
                        "{who} is orthographic with xmag {}, ymag {}, znear {}, zfar {} (glTF requires non-zero \
                         magnifications and 0 <= znear < zfar); orthographic cameras are skipped",
                        o.xmag, o.ymag, o.znear, o.zfar
                    )
                });
            }
        }
        let Some(p) = &camera.perspective else { continue };
        let mut bad = |field: &str, value: f32, rule: &str, instead: &str| {
            warnings.add(&format!("camera {field}"), || {
                format!("{who} has {field} {value}, but it must be {rule}: {instead}")
            });
        };
        let fov = "a 40° field of view is used instead";
        if !(p.yfov.is_finite() && p.yfov > 0.0) {
            bad("yfov", p.yfov, "positive", fov);
        } else if p.yfov >= super::view::MAX_FOV_Y {
            bad("yfov", p.yfov, "less than 3.1 rad (π makes a singular projection)", fov);
        }
        if !(p.znear.is_finite() && p.znear > 0.0) {
            bad("znear", p.znear, "positive", "0.05 m is used instead");
        }
        if let Some(a) = p.aspect_ratio.filter(|a| !(a.is_finite() && *a > 0.0)) {
            bad("aspectRatio", a, "positive", "ignored (the picture's own aspect ratio is used)");
        }
        if let Some(f) = p.zfar.filter(|&f| !(f.is_finite() && f > p.znear)) {
            bad("zfar", f, "greater than znear", "the far plane is placed from the scene's bounds instead");
        }
    }
}

/// KHR_lights_punctual: types, intensities, colours, ranges and cone angles.
pub(super) fn lights(root: &json::Root, warnings: &mut Warnings) {
    let lights = root.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref());
    for (i, light) in lights.iter().flat_map(|l| l.lights.iter()).enumerate() {
        let who = label("light", i, &light.name);
        if light.type_ == Checked::Invalid {
            warnings.add("light type", || {
                format!("{who} has an unknown type (glTF knows directional, point and spot): skipped")
            });
        }
        if !(light.intensity >= 0.0 && light.intensity.is_finite()) {
            warnings.add("light intensity", || {
                format!(
                    "{who} has intensity {} (glTF requires a finite value >= 0): 0 is used",
                    light.intensity
                )
            });
        }
        let [r, g, b] = light.color;
        if !light.color.iter().all(|c| (0.0..=1.0).contains(c)) {
            warnings.add("light color", || {
                format!(
                    "{who} has color ({r}, {g}, {b}), outside [0, 1] (glTF requires it): negative parts are taken \
                     as 0"
                )
            });
        }
        if let Some(range) = light.range.filter(|r| r.is_nan() || *r <= 0.0) {
            warnings.add("light range", || {
                format!(
                    "{who} has range {range} (glTF requires it to be positive): ignored, as every range is"
                )
            });
        }
        if light.type_ != Checked::Valid(LightType::Spot) {
            continue;
        }
        let Some(spot) = &light.spot else {
            warnings.add("spot missing", || {
                format!("{who} is a spot without its 'spot' object (glTF requires it): the default cones are used")
            });
            continue;
        };
        let (inner, outer) = (spot.inner_cone_angle, spot.outer_cone_angle);
        let half_pi = std::f32::consts::FRAC_PI_2;
        if !(inner >= 0.0 && inner < outer && outer <= half_pi) {
            warnings.add("cone angles", || {
                format!(
                    "{who} has innerConeAngle {inner} and outerConeAngle {outer} (glTF requires 0 <= \
                     innerConeAngle < outerConeAngle <= π/2): they are clamped into that range"
                )
            });
        }
    }
}

/// Factors in [0, 1] and known alpha modes.
pub(super) fn materials(root: &json::Root, warnings: &mut Warnings) {
    let unit = |v: f32| (0.0..=1.0).contains(&v);
    for (m, material) in root.materials.iter().enumerate() {
        let who = label("material", m, &material.name);
        let pbr = &material.pbr_metallic_roughness;
        let [r, g, b, a] = pbr.base_color_factor.0;
        if ![r, g, b, a].into_iter().all(unit) {
            warnings.add("base colour range", || {
                format!("{who} has baseColorFactor ({r}, {g}, {b}, {a}), outside [0, 1] (glTF requires it): clamped")
            });
        }
        for (field, v) in
            [("metallicFactor", pbr.metallic_factor.0), ("roughnessFactor", pbr.roughness_factor.0)]
        {
            if !unit(v) {
                warnings.add(&format!("{field} range"), || {
                    format!("{who} has {field} {v}, outside [0, 1] (glTF requires it): ignored (surfaces are diffuse)")
                });
            }
        }
        let [r, g, b] = material.emissive_factor.0;
        if ![r, g, b].into_iter().all(unit) {
            warnings.add("emissive range", || {
                format!(
                    "{who} has emissiveFactor ({r}, {g}, {b}), outside [0, 1] (glTF requires it): ignored"
                )
            });
        }
        if material.alpha_mode == Checked::Invalid {
            warnings.add("alpha mode", || {
                format!("{who} has an unknown alphaMode (glTF knows OPAQUE, MASK and BLEND): drawn opaque")
            });
        }
        if material.alpha_cutoff.is_some_and(|c| c.0.is_nan() || c.0 < 0.0) {
            warnings.add("alpha cutoff", || {
                format!("{who} has a negative alphaCutoff (glTF requires >= 0): ignored")
            });
        }
        if material.occlusion_texture.as_ref().is_some_and(|t| !unit(t.strength.0)) {
            warnings.add("occlusion strength", || {
                format!("{who} has an occlusion strength outside [0, 1] (glTF requires it): ignored")
            });
        }
    }
}

/// Samplers with known filters and wrap modes; images with one source and a known type.
/// A dangling index was refused earlier; an image with no source at all is refused here.
pub(super) fn textures(root: &json::Root, warnings: &mut Warnings) -> Result<(), Refused> {
    for (s, sampler) in root.samplers.iter().enumerate() {
        let fields = [
            ("magFilter", sampler.mag_filter.is_some_and(|f| f == Checked::Invalid)),
            ("minFilter", sampler.min_filter.is_some_and(|f| f == Checked::Invalid)),
            ("wrapS", sampler.wrap_s == Checked::Invalid),
            ("wrapT", sampler.wrap_t == Checked::Invalid),
        ];
        for (field, _) in fields.iter().filter(|(_, bad)| *bad) {
            warnings.add("sampler value", || {
                format!(
                    "{} has an unknown {field} (not a value glTF defines): ignored, like every sampler setting",
                    label("sampler", s, &sampler.name)
                )
            });
        }
    }
    for (i, image) in root.images.iter().enumerate() {
        let who = label("image", i, &image.name);
        match (&image.uri, image.buffer_view) {
            (None, None) => {
                return Err(format!("{who} has neither a uri nor a bufferView (glTF requires one)").into())
            }
            (Some(_), Some(_)) => warnings.add("image both", || {
                format!("{who} has both a uri and a bufferView (glTF allows one): the bufferView is used")
            }),
            (None, Some(v)) => {
                if image.mime_type.is_none() {
                    warnings.add("image mime missing", || {
                        format!("{who} lies in a bufferView but has no mimeType (glTF requires one): its bytes tell")
                    });
                }
                if root.buffer_views[v.value()].byte_stride.is_some() {
                    warnings.add("image stride", || {
                        format!(
                            "{who} lies in bufferView {}, which has a byteStride (glTF forbids it for images): \
                             read anyway",
                            v.value()
                        )
                    });
                }
            }
            (Some(_), None) => {}
        }
        let declared = image.mime_type.as_ref().map(|m| m.0.as_str());
        let declared = declared.or_else(|| image.uri.as_deref().and_then(data_uri_mime));
        if let Some(mime) = declared.filter(|m| !matches!(*m, "image/png" | "image/jpeg")) {
            warnings.add("image mime", || {
                format!("{who} has type '{mime}' (glTF knows image/png and image/jpeg): its bytes tell")
            });
        }
    }
    Ok(())
}
