//! The scene graph and meshes: nodes walked from the scene's roots, transforms baked,
//! primitives read and assembled into one world-space mesh.

use glam::{Mat3, Mat4, Quat, Vec2, Vec3, Vec4};
use gltf::json;
use json::accessor::ComponentType;
use json::mesh::{Mode, Semantic};
use json::validation::Checked;

use super::accessor::{to_f32, to_u32, vec3s, Expect, Source};
use super::limits::{check_position, within_limit};
use super::textures::PendingImages;
use super::{label, GltfErrorKind, Refused};
use super::{Warnings, MAX_TRIANGLES, MAX_VERTICES};
use crate::scene::{Mesh, Object, Texture, NO_TEXTURE};

/// One primitive's vertices before they join the mesh (object space, then world space).
#[derive(Default)]
pub(super) struct Primitive {
    pub(super) positions: Vec<Vec3>,
    pub(super) normals: Option<Vec<Vec3>>,
    pub(super) albedo: Vec<Vec3>,
    pub(super) uvs: Option<Vec<Vec2>>,
    pub(super) texture: u32,
    pub(super) triangles: Vec<[u32; 3]>,
}

/// A light or camera found on a node, with the node's world transform.
pub(super) struct Placed {
    pub(super) node: usize,
    pub(super) index: usize,
    pub(super) world: Mat4,
}

pub(super) struct Loader<'a> {
    pub(super) src: &'a Source<'a>,
    pub(super) warnings: &'a mut Warnings,
    pub(super) mesh: Mesh,
    pub(super) objects: Vec<Object>,
    pub(super) textures: Vec<Texture>,
    /// The image sources primitives sample, decoded after the walk.
    pub(super) pending: PendingImages<'a>,
    pub(super) lights: Vec<Placed>,
    pub(super) cameras: Vec<Placed>,
    walked: Walked,
}

/// What the walk met, to say why a file that draws nothing does not.
#[derive(Default)]
struct Walked {
    /// Which nodes were walked, as messages name them ("the default scene 0 'main'").
    scene: String,
    roots: usize,
    nodes: usize,
    mesh_nodes: usize,
    /// The first node with a mesh that was skipped for its singular transform.
    first_singular: Option<String>,
    /// Primitives of the meshes on nodes that were not skipped.
    primitives: usize,
}

impl<'a> Loader<'a> {
    pub(super) fn new(src: &'a Source<'a>, warnings: &'a mut Warnings) -> Self {
        Loader {
            src,
            warnings,
            mesh: Mesh::default(),
            objects: Vec::new(),
            textures: Vec::new(),
            pending: PendingImages::default(),
            lights: Vec::new(),
            cameras: Vec::new(),
            walked: Walked::default(),
        }
    }

    pub(super) fn root(&self) -> &'a json::Root {
        &self.src.root
    }

    /// The root nodes of the default scene, else of the first, else every parentless node.
    fn root_nodes(&mut self) -> Result<Vec<usize>, Refused> {
        let root = self.root();
        let nodes = |s: &json::Scene| s.nodes.iter().map(|n| n.value()).collect();
        if let Some(index) = root.scene {
            let scene = root.scenes.get(index.value());
            let scene = scene.ok_or_else(|| format!("the default scene {} does not exist", index.value()))?;
            self.walked.scene = format!("the default {}", label("scene", index.value(), &scene.name));
            return Ok(nodes(scene));
        }
        if let Some(first) = root.scenes.first() {
            self.walked.scene =
                format!("{} (the file names no default scene)", label("scene", 0, &first.name));
            return Ok(nodes(first));
        }
        self.walked.scene = "the file (it has no scene)".into();
        self.warnings.add("no scene", || "the file has no scene: drawing every node without a parent".into());
        let mut is_child = vec![false; root.nodes.len()];
        for child in root.nodes.iter().flat_map(|n| n.children.iter().flatten()) {
            if let Some(flag) = is_child.get_mut(child.value()) {
                *flag = true;
            }
        }
        Ok((0..root.nodes.len()).filter(|&i| !is_child[i]).collect())
    }

    /// Walks the node tree depth first, in file order, baking transforms.
    pub(super) fn load_scene(&mut self) -> Result<(), Refused> {
        let roots = self.root_nodes()?;
        self.walked.roots = roots.len();
        let count = self.root().nodes.len();
        let mut visited = vec![false; count];
        let mut stack: Vec<(usize, Mat4)> = roots.into_iter().rev().map(|n| (n, Mat4::IDENTITY)).collect();
        while let Some((index, parent)) = stack.pop() {
            let node = self
                .root()
                .nodes
                .get(index)
                .ok_or_else(|| format!("node {index} does not exist ({count} nodes)"))?;
            if std::mem::replace(&mut visited[index], true) {
                self.warnings.add("node twice", || {
                    format!("node {index} is reached twice (the node graph is not a tree): drawn once")
                });
                continue;
            }
            let world = parent * local_transform(node).map_err(|e| e.within(&format!("node {index}")))?;
            self.walked.nodes += 1;
            self.visit_node(index, node, &world)?;
            for child in node.children.iter().flatten().rev() {
                stack.push((child.value(), world));
            }
        }
        Ok(())
    }

    fn visit_node(&mut self, index: usize, node: &json::Node, world: &Mat4) -> Result<(), Refused> {
        let position = world.transform_point3(Vec3::ZERO);
        if node.skin.is_some() {
            self.warnings.add("skin", || {
                "skinning is not supported: skinned meshes are drawn in their bind pose".into()
            });
        }
        if let Some(light) = node.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref()) {
            let what = format!("light {}", light.light.value());
            check_position(&node_label(index, node), &what, position)?;
            self.lights.push(Placed { node: index, index: light.light.value(), world: *world });
        }
        if let Some(camera) = node.camera {
            check_position(&node_label(index, node), &format!("camera {}", camera.value()), position)?;
            self.cameras.push(Placed { node: index, index: camera.value(), world: *world });
        }
        if let Some(mesh) = node.mesh {
            self.load_mesh(index, node, mesh.value(), world)?;
        }
        Ok(())
    }

    /// One object: every primitive of the node's mesh, baked into world space.
    fn load_mesh(
        &mut self,
        node_index: usize,
        node: &json::Node,
        mesh_index: usize,
        world: &Mat4,
    ) -> Result<(), Refused> {
        let mesh = self.root().meshes.get(mesh_index);
        let mesh =
            mesh.ok_or_else(|| format!("node {node_index} uses mesh {mesh_index}, which does not exist"))?;
        self.walked.mesh_nodes += 1;
        let linear = Mat3::from_mat4(*world);
        let det = linear.determinant();
        if det == 0.0 || !det.is_finite() {
            self.walked.first_singular.get_or_insert_with(|| node_label(node_index, node));
            self.warnings.add("singular", || {
                format!(
                    "node {node_index} has a transform that flattens it (determinant 0): its mesh is skipped"
                )
            });
            return Ok(());
        }
        let normal_matrix = linear.inverse().transpose();
        let (first_vertex, first_triangle) = (self.mesh.vertex_count(), self.mesh.triangle_count());
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            self.walked.primitives += 1;
            let what = format!("mesh {mesh_index} primitive {p}");
            let Some(mut prim) = self.read_primitive(primitive, &what)? else { continue };
            if prim.normals.is_none() {
                self.warnings.add("no normals", || {
                    format!("{what} has no NORMAL attribute: flat normals are generated (glTF's rule)")
                });
            }
            let who = node_label(node_index, node);
            let repaired = bake(&mut prim, world, &normal_matrix, det < 0.0)
                .map_err(|e| e.within(&format!("{what} (on {who})")))?;
            if let Some((k, &p)) = prim.positions.iter().enumerate().find(|(_, p)| !within_limit(**p)) {
                check_position(&who, &format!("vertex {k} of {what}"), p)?;
            }
            if repaired > 0 {
                self.warnings.add("bad normals", || {
                    format!("{what} has {repaired} zero or non-finite normals: replaced by their triangles' normal")
                });
            }
            self.append(prim)?;
        }
        if self.mesh.triangle_count() > first_triangle {
            let name = node
                .name
                .clone()
                .or_else(|| mesh.name.clone())
                .unwrap_or_else(|| format!("node {node_index}"));
            self.objects.push(Object {
                name,
                first_triangle,
                triangle_count: self.mesh.triangle_count() - first_triangle,
                first_vertex,
                vertex_count: self.mesh.vertex_count() - first_vertex,
                transform: Mat4::IDENTITY,
            });
        }
        Ok(())
    }

    /// Reads a primitive's attributes and triangles; `None` when it is skipped.
    fn read_primitive(
        &mut self,
        primitive: &json::mesh::Primitive,
        what: &str,
    ) -> Result<Option<Primitive>, Refused> {
        let Some(mode) = self.triangle_mode(primitive.mode) else { return Ok(None) };
        let attribute = |s: Semantic| primitive.attributes.get(&Checked::Valid(s)).map(|i| i.value());
        let Some(position) = attribute(Semantic::Positions) else {
            self.warnings.add("no positions", || format!("{what} has no POSITION attribute: skipped"));
            return Ok(None);
        };
        if primitive.targets.as_ref().is_some_and(|t| !t.is_empty()) {
            self.warnings.add("morph", || {
                "morph targets are not supported: meshes are drawn in their base shape".into()
            });
        }
        let room = Expect::AtMost(MAX_VERTICES - self.mesh.vertex_count(), "10000000 vertices in all");
        let positions = self.vec3s(position, &format!("POSITION of {what}"), room)?;
        let n = positions.len();
        let mut prim = Primitive { positions, texture: NO_TEXTURE, ..Default::default() };
        if let Some(normal) = attribute(Semantic::Normals) {
            let normals = self.vec3s(normal, &format!("NORMAL of {what}"), Expect::Exactly(n))?;
            // The Khronos glTF-Validator's tolerance: what it accepts is silent here too.
            let off = |v: &Vec3| v.is_finite() && *v != Vec3::ZERO && (v.length() - 1.0).abs() > 0.00674;
            let bad = normals.iter().filter(|v| off(v)).count();
            if bad > 0 {
                self.warnings.add("normal length", || {
                    format!("NORMAL of {what} has {bad} vectors that are not of unit length (glTF requires it): they are normalised")
                });
            }
            prim.normals = Some(normals);
        }
        let (factor, texture) = self.material(primitive.material.map(|m| m.value()))?;
        prim.albedo = self.vertex_colours(attribute(Semantic::Colors(0)), n, what)?;
        for a in &mut prim.albedo {
            *a = (*a * factor).clamp(Vec3::ZERO, Vec3::ONE);
        }
        if let Some((slot, set)) = texture {
            self.add_texture(&mut prim, slot, set, attribute(Semantic::TexCoords(set)), what)?;
        }
        let indices = match primitive.indices {
            Some(i) => Some(self.read_indices(i.value(), n, what)?),
            None => None,
        };
        prim.triangles = assemble(mode, indices.as_deref(), n);
        self.check_corners(mode, indices.as_ref().map_or(n, Vec::len), indices.is_some(), what);
        let t = prim.triangles.len();
        if t > MAX_TRIANGLES - self.mesh.triangle_count() {
            return Err(format!(
                "{what} has {t} triangles: more than this loader accepts ({MAX_TRIANGLES} in all)"
            )
            .into());
        }
        if prim.normals.is_none() && 3 * t > MAX_VERTICES - self.mesh.vertex_count() {
            return Err(format!(
                "{what}: flat normals need {} vertices, more than {MAX_VERTICES} in all",
                3 * t
            )
            .into());
        }
        Ok(Some(prim))
    }

    /// Warns where the index (or vertex) count does not fit the mode: the corners left
    /// over make no triangle and are dropped.
    fn check_corners(&mut self, mode: Mode, corners: usize, indexed: bool, what: &str) {
        let unit = if indexed { "indices" } else { "vertices (no indices)" };
        let name = mode_name(mode);
        if mode == Mode::Triangles && !corners.is_multiple_of(3) {
            self.warnings.add(&format!("corners {name}"), || {
                format!(
                    "{what} has {corners} {unit}, not a multiple of 3 for {name}: the last {} are dropped",
                    corners % 3
                )
            });
        } else if mode != Mode::Triangles && corners < 3 {
            self.warnings.add(&format!("corners {name}"), || {
                format!("{what} has {corners} {unit}, fewer than the 3 a {name} needs: it draws nothing")
            });
        }
    }

    /// The mode as a triangle mode, or `None` (with a warning) for points and lines.
    fn triangle_mode(&mut self, mode: Checked<Mode>) -> Option<Mode> {
        match mode {
            Checked::Valid(m @ (Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)) => Some(m),
            Checked::Valid(m) => {
                let name = mode_name(m);
                self.warnings.add(&format!("mode {name}"), || {
                    format!("primitives of mode {name} are not supported (only triangles): skipped")
                });
                None
            }
            Checked::Invalid => {
                self.warnings.add("mode invalid", || "primitives of an unknown mode: skipped".into());
                None
            }
        }
    }

    fn vec3s(&self, index: usize, what: &str, expect: Expect) -> Result<Vec<Vec3>, Refused> {
        Ok(vec3s(&self.src.read(index, what, &[3], expect, to_f32)?.0))
    }

    fn read_indices(&mut self, index: usize, n: usize, what: &str) -> Result<Vec<u32>, Refused> {
        let label = format!("indices of {what}");
        let acc = self.src.accessor(index)?;
        let mut restart = None;
        if let Checked::Valid(c) = acc.component_type {
            if matches!(c.0, ComponentType::I8 | ComponentType::I16 | ComponentType::F32) {
                return Err(format!("accessor {index} ({label}) is not of an unsigned integer type").into());
            }
            if acc.normalized {
                return Err(format!(
                    "accessor {index} ({label}) is normalized (glTF forbids it for indices)"
                )
                .into());
            }
            restart = Some(match c.0 {
                ComponentType::U8 => u8::MAX as u32,
                ComponentType::U16 => u16::MAX as u32,
                _ => u32::MAX,
            });
        }
        let limit = Expect::AtMost(3 * MAX_TRIANGLES, "60000000 indices");
        let (indices, _) = self.src.read(index, &label, &[1], limit, to_u32)?;
        if let Some((k, &i)) = indices.iter().enumerate().find(|(_, &i)| i as usize >= n) {
            return Err(format!("{label}: index {k} is {i}, but the primitive has only {n} vertices").into());
        }
        if let Some(k) = restart.and_then(|r| indices.iter().position(|&i| i == r)) {
            self.warnings.add("restart", || {
                format!(
                    "{label}: index {k} is {}, the primitive restart value, which glTF forbids: used as a vertex",
                    indices[k]
                )
            });
        }
        Ok(indices)
    }

    /// COLOR_0 (RGB or RGBA; alpha ignored) or white.
    fn vertex_colours(&mut self, colour: Option<usize>, n: usize, what: &str) -> Result<Vec<Vec3>, Refused> {
        let Some(index) = colour else { return Ok(vec![Vec3::ONE; n]) };
        let label = format!("COLOR_0 of {what}");
        let (flat, dims) = self.src.read(index, &label, &[3, 4], Expect::Exactly(n), to_f32)?;
        if flat.iter().any(|v| !(0.0..=1.0).contains(v)) {
            self.warnings.add("colour range", || {
                format!("{label} has values outside [0, 1] (glTF requires them within): clamped")
            });
        }
        Ok(flat.chunks_exact(dims).map(|c| Vec3::new(c[0], c[1], c[2])).collect())
    }

    /// Joins a baked primitive to the mesh.
    fn append(&mut self, prim: Primitive) -> Result<(), Refused> {
        let n = prim.positions.len();
        if n > MAX_VERTICES - self.mesh.vertex_count() {
            let message = format!("more than {MAX_VERTICES} vertices (after unsharing for flat normals)");
            return Err(Refused::new(GltfErrorKind::Limit, message));
        }
        let base = self.mesh.vertex_count() as u32;
        self.mesh.positions.extend(prim.positions);
        self.mesh.normals.extend(prim.normals.unwrap_or_default());
        self.mesh.albedo.extend(prim.albedo);
        self.mesh.uvs.extend(prim.uvs.unwrap_or_else(|| vec![Vec2::ZERO; n]));
        self.mesh.texture.extend(std::iter::repeat_n(prim.texture, n));
        self.mesh.indices.extend(prim.triangles.iter().flatten().map(|i| base + i));
        Ok(())
    }

    pub(super) fn no_triangles_message(&self) -> String {
        format!("no triangles to draw: {}", self.why_no_triangles())
    }

    /// The likeliest reason a file draws nothing, from what the walk counted: the first
    /// stage at which everything was lost.
    fn why_no_triangles(&self) -> String {
        let w = &self.walked;
        let singular = self.warnings.count("singular");
        if w.roots == 0 {
            return format!("{} has no nodes", w.scene);
        }
        if w.mesh_nodes == 0 {
            return format!("none of the nodes of {} has a mesh ({} reached)", w.scene, w.nodes);
        }
        if singular == w.mesh_nodes {
            let node = w.first_singular.as_deref().unwrap_or("a node");
            let which = if singular == 1 {
                node.to_owned()
            } else {
                format!("every node with a mesh ({node} and {} more)", singular - 1)
            };
            return format!(
                "{which} has a singular transform (e.g. a zero scale), which flattens its mesh to nothing: give it a \
                 non-zero scale"
            );
        }
        let also = match singular {
            0 => String::new(),
            n => format!(" ({n} of the {} nodes with a mesh also have a singular transform)", w.mesh_nodes),
        };
        if w.primitives == 0 {
            return format!("the meshes of its nodes have no primitives{also}");
        }
        let no_position = self.warnings.count("no positions");
        let mut modes: Vec<&str> = ["POINTS", "LINES", "LINE_LOOP", "LINE_STRIP"]
            .into_iter()
            .filter(|m| self.warnings.count(&format!("mode {m}")) > 0)
            .collect();
        if self.warnings.count("mode invalid") > 0 {
            modes.push("unknown-mode");
        }
        let skipped: usize = ["POINTS", "LINES", "LINE_LOOP", "LINE_STRIP", "invalid"]
            .into_iter()
            .map(|m| self.warnings.count(&format!("mode {m}")))
            .sum();
        if no_position == w.primitives {
            format!("no primitive has a POSITION attribute{also}")
        } else if skipped > 0 && skipped + no_position == w.primitives {
            let or = if no_position > 0 { ", or have no POSITION" } else { "" };
            let modes = modes.join("/");
            format!(
                "the scene has only {modes} primitives, which are not supported (only triangles, strips and \
                 fans){or}{also}"
            )
        } else {
            format!("its primitives have too few vertices or indices to make a triangle{also}")
        }
    }
}

/// `node 3 'lamp'`, or `node 3` when it has no name: how messages name a node.
pub(super) fn node_label(index: usize, node: &json::Node) -> String {
    match &node.name {
        Some(name) => format!("node {index} '{name}'"),
        None => format!("node {index}"),
    }
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::Points => "POINTS",
        Mode::Lines => "LINES",
        Mode::LineLoop => "LINE_LOOP",
        Mode::LineStrip => "LINE_STRIP",
        Mode::Triangles => "TRIANGLES",
        Mode::TriangleStrip => "TRIANGLE_STRIP",
        Mode::TriangleFan => "TRIANGLE_FAN",
    }
}

/// A node's local matrix: `matrix`, or translation · rotation · scale.
fn local_transform(node: &json::Node) -> Result<Mat4, Refused> {
    let m = match node.matrix {
        Some(m) => Mat4::from_cols_array(&m),
        None => {
            let q = Quat::from_array(node.rotation.as_ref().map_or([0.0, 0.0, 0.0, 1.0], |r| r.0));
            // Exporters write quaternions rounded to a few digits: renormalise.
            let q = Vec4::from(q)
                .try_normalize()
                .map(Quat::from_vec4)
                .ok_or("its rotation is not a quaternion")?;
            let s = Vec3::from(node.scale.unwrap_or([1.0; 3]));
            Mat4::from_scale_rotation_translation(s, q, Vec3::from(node.translation.unwrap_or([0.0; 3])))
        }
    };
    if !m.is_finite() {
        return Err("its transform is not finite".into());
    }
    Ok(m)
}

/// Triangles from an index list (or 0..n) in the given triangle mode.
pub(super) fn assemble(mode: Mode, indices: Option<&[u32]>, n: usize) -> Vec<[u32; 3]> {
    let at = |k: usize| indices.map_or(k as u32, |i| i[k]);
    let len = indices.map_or(n, <[u32]>::len);
    let corners = len.saturating_sub(2);
    match mode {
        Mode::TriangleStrip => {
            // Every other triangle is reversed so that they all keep the first one's winding.
            (0..corners)
                .map(
                    |k| {
                        if k % 2 == 0 {
                            [at(k), at(k + 1), at(k + 2)]
                        } else {
                            [at(k + 1), at(k), at(k + 2)]
                        }
                    },
                )
                .collect()
        }
        Mode::TriangleFan => (0..corners).map(|k| [at(0), at(k + 1), at(k + 2)]).collect(),
        _ => (0..len / 3).map(|t| [at(3 * t), at(3 * t + 1), at(3 * t + 2)]).collect(),
    }
}

/// Moves a primitive into world space: positions, normals by the inverse transpose,
/// winding reversed under a mirroring transform, and missing normals made. Returns how
/// many of the file's normals were unusable (and repaired).
fn bake(prim: &mut Primitive, world: &Mat4, normal_matrix: &Mat3, mirrored: bool) -> Result<usize, Refused> {
    for (k, p) in prim.positions.iter_mut().enumerate() {
        if !p.is_finite() {
            return Err(format!("vertex {k} has a position that is not finite ({p})").into());
        }
        *p = world.transform_point3(*p);
        if !p.is_finite() {
            return Err(format!("vertex {k} is not finite after its node's transform ({p})").into());
        }
    }
    if mirrored {
        // A mirror turns counter-clockwise into clockwise; glTF 2.0 §3.7.4 asks to flip.
        prim.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    }
    let Some(normals) = prim.normals.as_mut() else {
        unshare(prim);
        return Ok(0);
    };
    for n in normals.iter_mut() {
        *n = (*normal_matrix * *n).try_normalize().unwrap_or(Vec3::ZERO);
    }
    Ok(repair_normals(&prim.positions, &prim.triangles, normals))
}

/// Zero normals (zero or not finite in the file) become the area-weighted mean of the
/// normals of the triangles around the vertex (+Y if those are degenerate too).
fn repair_normals(positions: &[Vec3], triangles: &[[u32; 3]], normals: &mut [Vec3]) -> usize {
    let broken = normals.iter().filter(|n| **n == Vec3::ZERO).count();
    if broken == 0 {
        return 0;
    }
    let mut sums = vec![Vec3::ZERO; normals.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let area_normal = (b - a).cross(c - a);
        t.iter().for_each(|&i| sums[i as usize] += area_normal);
    }
    for (n, sum) in normals.iter_mut().zip(sums).filter(|(n, _)| **n == Vec3::ZERO) {
        *n = sum.try_normalize().unwrap_or(Vec3::Y);
    }
    broken
}

/// Gives every triangle its own three vertices with the face normal: glTF's flat normals
/// for a primitive without NORMAL. Sharing a corner between faces would bend the light
/// of a two-triangle wall by its neighbours' orientation, and per-vertex lighting (and
/// refinement, which interpolates normals) would spread that over the whole face.
fn unshare(prim: &mut Primitive) {
    let corners: Vec<usize> = prim.triangles.iter().flatten().map(|&i| i as usize).collect();
    let pick = |v: &[Vec3]| corners.iter().map(|&i| v[i]).collect::<Vec<_>>();
    let positions = pick(&prim.positions);
    prim.albedo = pick(&prim.albedo);
    prim.uvs = prim.uvs.as_ref().map(|uvs| corners.iter().map(|&i| uvs[i]).collect());
    let mut normals = Vec::with_capacity(positions.len());
    for t in positions.chunks_exact(3) {
        let n = (t[1] - t[0]).cross(t[2] - t[0]).try_normalize().unwrap_or(Vec3::ZERO);
        normals.extend([n; 3]);
    }
    prim.positions = positions;
    prim.normals = Some(normals);
    prim.triangles = (0..corners.len() as u32 / 3).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
}
