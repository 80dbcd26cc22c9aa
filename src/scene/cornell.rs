//! The procedural Cornell box: the built-in scenes "cornell" and "cornell-dense".
//!
//! The room is x in [-1, 1], y in [0, 2], z in [-1, 1], open at z = +1 where the camera
//! looks in. Five walls (red on the left, green on the right, white elsewhere) face into
//! the room; two white boxes stand on the floor with their five visible faces pointing
//! out.
//!
//! Tessellation: every face is a regular grid of nearly square cells of one size for the
//! whole scene, so per-vertex lighting is equally smooth everywhere. Each cell is a quad
//! with its own four vertices (two triangles). That is what the thesis' test scenes do:
//! their vertex/triangle ratio is about 2, which only unshared quads give (a grid that
//! shares vertices between its cells has a ratio of about 0.5). Neighbouring cells still
//! compute their shared corners with the same expression, so the copies are bit-identical
//! and the surface has no cracks.

use glam::{Mat3, Vec3};

use super::{Camera, Mesh, Object, Scene, SpotLight};

/// How finely the surfaces are tessellated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Density {
    /// "cornell": about 6.5k vertices and 3.2k triangles.
    Default,
    /// "cornell-dense": about 65k vertices and 32k triangles.
    Dense,
}

impl Density {
    fn scene_name(self) -> &'static str {
        match self {
            Density::Default => "cornell",
            Density::Dense => "cornell-dense",
        }
    }

    /// (vertices, triangles) of the thesis' scene of the same name: the counts we aim at.
    fn target_counts(self) -> (usize, usize) {
        match self {
            Density::Default => (6_565, 3_249),
            Density::Dense => (65_542, 32_418),
        }
    }
}

const WHITE: Vec3 = Vec3::new(0.73, 0.73, 0.73);
const RED: Vec3 = Vec3::new(0.63, 0.065, 0.05);
const GREEN: Vec3 = Vec3::new(0.14, 0.45, 0.091);

/// Edge length of the room; cell sizes are `ROOM_SIZE / k` so wall cells are exact squares.
const ROOM_SIZE: f32 = 2.0;
/// Upper bound of the cell-size search (cells along a wall); far past the dense target.
const MAX_WALL_CELLS: usize = 400;

/// Every quad owns its corners (see the module docs).
const VERTICES_PER_QUAD: usize = 4;
const TRIANGLES_PER_QUAD: usize = 2;

/// One rectangular face: `center`, and full edge vectors `u` and `v`. The normal is the
/// direction of `u × v`, which makes the grid's triangles counter-clockwise around it.
#[derive(Clone, Copy, Debug)]
struct Face {
    center: Vec3,
    u: Vec3,
    v: Vec3,
    albedo: Vec3,
}

impl Face {
    fn new(center: Vec3, u: Vec3, v: Vec3, albedo: Vec3) -> Self {
        Face { center, u, v, albedo }
    }

    fn normal(&self) -> Vec3 {
        self.u.cross(self.v).normalize()
    }

    /// Cells along `u` and `v` for a target cell size `h` (at least one each way).
    fn cells(&self, h: f32) -> (usize, usize) {
        (cells_along(self.u.length(), h), cells_along(self.v.length(), h))
    }
}

fn cells_along(length: f32, h: f32) -> usize {
    ((length / h).round() as usize).max(1)
}

/// A box standing on the floor: footprint centre and size, turned about +Y by `yaw_deg`.
struct BoxSpec {
    name: &'static str,
    center: Vec3,
    size: Vec3,
    yaw_deg: f32,
}

const TALL_BOX: BoxSpec = BoxSpec {
    name: "tall-box",
    center: Vec3::new(-0.33, 0.6, -0.3),
    size: Vec3::new(0.6, 1.2, 0.6),
    yaw_deg: 17.0,
};

const SHORT_BOX: BoxSpec = BoxSpec {
    name: "short-box",
    center: Vec3::new(0.35, 0.3, 0.3),
    size: Vec3::new(0.6, 0.6, 0.6),
    yaw_deg: -17.0,
};

/// The five walls, in object order, normals pointing into the room.
fn walls() -> Vec<(&'static str, Vec<Face>)> {
    let (x, y, z) = (Vec3::X * ROOM_SIZE, Vec3::Y * ROOM_SIZE, Vec3::Z * ROOM_SIZE);
    let wall = |name, center, u, v, albedo| (name, vec![Face::new(center, u, v, albedo)]);
    vec![
        wall("floor", Vec3::new(0.0, 0.0, 0.0), z, x, WHITE), // z × x = +y
        wall("ceiling", Vec3::new(0.0, 2.0, 0.0), x, z, WHITE), // x × z = -y
        wall("back-wall", Vec3::new(0.0, 1.0, -1.0), x, y, WHITE), // x × y = +z
        wall("left-wall", Vec3::new(-1.0, 1.0, 0.0), y, z, RED), // y × z = +x
        wall("right-wall", Vec3::new(1.0, 1.0, 0.0), z, y, GREEN), // z × y = -x
    ]
}

/// The five visible faces of a box (the bottom rests on the floor), normals outward.
fn box_faces(spec: &BoxSpec) -> Vec<Face> {
    let s = spec.size;
    let e = s * 0.5;
    let (x, y, z) = (Vec3::X * s.x, Vec3::Y * s.y, Vec3::Z * s.z);
    // Local frame first (centre offset, u, v with u × v outward), then turn and place.
    let local = [
        (Vec3::new(e.x, 0.0, 0.0), y, z),  // +x
        (Vec3::new(-e.x, 0.0, 0.0), z, y), // -x
        (Vec3::new(0.0, e.y, 0.0), z, x),  // +y (top)
        (Vec3::new(0.0, 0.0, e.z), x, y),  // +z
        (Vec3::new(0.0, 0.0, -e.z), y, x), // -z
    ];
    // A matrix rather than a quaternion: its middle row is exactly (0, 1, 0), so heights
    // survive the turn bit for bit and the bottom edges sit exactly on the floor.
    let turn = Mat3::from_rotation_y(spec.yaw_deg.to_radians());
    local.iter().map(|&(c, u, v)| Face::new(spec.center + turn * c, turn * u, turn * v, WHITE)).collect()
}

/// Every object with its faces, in the order the objects appear in the mesh.
fn layout() -> Vec<(&'static str, Vec<Face>)> {
    let mut objects = walls();
    for spec in [&TALL_BOX, &SHORT_BOX] {
        objects.push((spec.name, box_faces(spec)));
    }
    objects
}

fn quad_count(layout: &[(&str, Vec<Face>)], h: f32) -> usize {
    let faces = layout.iter().flat_map(|(_, faces)| faces);
    faces.map(|f| f.cells(h)).map(|(nu, nv)| nu * nv).sum()
}

/// The worse of the relative vertex and triangle errors against the target counts.
fn count_error(layout: &[(&str, Vec<Face>)], h: f32, density: Density) -> f32 {
    let (target_v, target_t) = density.target_counts();
    let quads = quad_count(layout, h);
    let rel = |n: usize, target: usize| (n as f32 / target as f32 - 1.0).abs();
    rel(quads * VERTICES_PER_QUAD, target_v).max(rel(quads * TRIANGLES_PER_QUAD, target_t))
}

/// The cell size whose counts come closest to the density's targets. Searching (rather
/// than a formula from the area) accounts for the rounding of the per-face cell counts.
fn cell_size(layout: &[(&str, Vec<Face>)], density: Density) -> f32 {
    (1..=MAX_WALL_CELLS)
        .map(|k| ROOM_SIZE / k as f32)
        .min_by(|&a, &b| count_error(layout, a, density).total_cmp(&count_error(layout, b, density)))
        .expect("the search range is not empty")
}

/// Appends one quad with its own four vertices: triangles (0, 1, 2) and (0, 2, 3).
fn push_quad(mesh: &mut Mesh, corners: [Vec3; 4], normal: Vec3, albedo: Vec3) {
    let base = mesh.positions.len() as u32;
    for corner in corners {
        mesh.positions.push(corner);
        mesh.normals.push(normal);
        mesh.albedo.push(albedo);
    }
    mesh.indices.extend([0, 1, 2, 0, 2, 3].map(|i| base + i));
}

/// Appends a face as a grid of quads with cells of about `h`.
fn push_face(mesh: &mut Mesh, face: &Face, h: f32) {
    let (nu, nv) = face.cells(h);
    let normal = face.normal();
    let origin = face.center - 0.5 * (face.u + face.v);
    // From integer grid coordinates, so a corner shared by neighbouring cells is the
    // very same float in each of them (no hairline cracks).
    let corner =
        |i: usize, j: usize| origin + face.u * (i as f32 / nu as f32) + face.v * (j as f32 / nv as f32);
    for j in 0..nv {
        for i in 0..nu {
            let quad = [corner(i, j), corner(i + 1, j), corner(i + 1, j + 1), corner(i, j + 1)];
            push_quad(mesh, quad, normal, face.albedo);
        }
    }
}

/// Tessellates every object into one mesh and records each object's triangle range.
fn build_mesh(layout: &[(&'static str, Vec<Face>)], h: f32) -> (Mesh, Vec<Object>) {
    let mut mesh = Mesh::default();
    let mut objects = Vec::with_capacity(layout.len());
    for (name, faces) in layout {
        let (first_triangle, first_vertex) = (mesh.triangle_count(), mesh.vertex_count());
        for face in faces {
            push_face(&mut mesh, face, h);
        }
        objects.push(Object {
            name: (*name).to_string(),
            first_triangle,
            triangle_count: mesh.triangle_count() - first_triangle,
            first_vertex,
            vertex_count: mesh.vertex_count() - first_vertex,
            transform: glam::Mat4::IDENTITY,
        });
    }
    (mesh, objects)
}

/// A spot just under the ceiling, straight down, lighting most of the floor directly.
fn light() -> SpotLight {
    SpotLight {
        position: Vec3::new(0.0, 1.9, 0.0),
        direction: Vec3::NEG_Y,
        inner_cone: 40f32.to_radians(),
        outer_cone: 60f32.to_radians(),
        intensity: 6.0,
        color: Vec3::ONE,
    }
}

/// Looking in through the open side. At z = 3.4 a 40° vertical field of view shows only
/// ±0.87 m of the 2 m high opening; from z = 3.9 it shows ±1.06 m, the whole opening with
/// a thin margin (horizontally, at 16:9, it is wider still).
fn camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, 1.0, 3.9),
        target: Vec3::new(0.0, 1.0, 0.0),
        up: Vec3::Y,
        fov_y: 40f32.to_radians(),
        near: 0.05,
        far: 20.0,
    }
}

/// Builds the Cornell box at the given tessellation density.
pub fn cornell(density: Density) -> Scene {
    let layout = layout();
    let h = cell_size(&layout, density);
    let (mesh, objects) = build_mesh(&layout, h);
    Scene {
        name: density.scene_name().to_string(),
        mesh,
        objects,
        light: light(),
        camera: camera(),
        textures: Vec::new(),
    }
}

/// "cornell-textured": the Cornell box with its tall box in a blue-and-yellow checker,
/// through a base-colour texture: the built-in scene with a texture, whose colours a
/// path tracer and the surface wave both carry onto the floor. Each face of the box
/// maps the texture flat, once per 0.5 m, so a checker square is 12.5 cm.
pub fn cornell_textured() -> Scene {
    let mut scene = cornell(Density::Default);
    scene.name = "cornell-textured".into();
    let (blue, yellow) = ([40, 60, 230, 255], [240, 220, 40, 255]);
    let rgba = (0..16).flat_map(|i| if (i % 4 + i / 4) % 2 == 0 { blue } else { yellow }).collect();
    scene.textures.push(super::Texture { name: "checker".into(), width: 4, height: 4, rgba });
    let mesh = &mut scene.mesh;
    mesh.uvs = vec![glam::Vec2::ZERO; mesh.vertex_count()];
    mesh.texture = vec![super::NO_TEXTURE; mesh.vertex_count()];
    let tall = scene.objects.iter().find(|o| o.name == "tall-box").expect("the tall box");
    for v in tall.first_vertex..tall.first_vertex + tall.vertex_count {
        let (p, n) = (mesh.positions[v], mesh.normals[v]);
        // Planar per face: the top in x and z, the sides along the face and down.
        let uv = if n.y.abs() > 0.5 {
            glam::Vec2::new(p.x, p.z)
        } else {
            glam::Vec2::new(n.cross(Vec3::Y).dot(p), -p.y)
        };
        (mesh.uvs[v], mesh.texture[v], mesh.albedo[v]) = (uv * 2.0, 0, Vec3::ONE);
    }
    scene
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4;

    const DENSITIES: [Density; 2] = [Density::Default, Density::Dense];
    const OBJECT_NAMES: [&str; 7] =
        ["floor", "ceiling", "back-wall", "left-wall", "right-wall", "tall-box", "short-box"];

    fn scenes() -> Vec<Scene> {
        DENSITIES.iter().map(|&d| cornell(d)).collect()
    }

    /// The indices of the vertices the object's triangles use (with repeats).
    fn object_vertices(scene: &Scene, name: &str) -> Vec<usize> {
        let object = scene.object(name).expect("object exists");
        let tris = object.first_triangle..object.first_triangle + object.triangle_count;
        tris.flat_map(|t| scene.mesh.triangle(t)).map(|i| i as usize).collect()
    }

    fn within(n: usize, target: usize, tolerance: f32) -> bool {
        (n as f32 / target as f32 - 1.0).abs() <= tolerance
    }

    #[test]
    fn counts_are_near_the_thesis_scenes() {
        for density in DENSITIES {
            let scene = cornell(density);
            let (v, t) = (scene.mesh.vertex_count(), scene.mesh.triangle_count());
            let (target_v, target_t) = density.target_counts();
            let layout = layout();
            let h = cell_size(&layout, density);
            println!("{}: {v} vertices, {t} triangles, cell {h:.5} m", scene.name);
            for (name, faces) in &layout {
                let cells: Vec<_> = faces.iter().map(|f| f.cells(h)).collect();
                println!("  {name}: {cells:?}");
            }
            assert!(within(v, target_v, 0.03), "{}: {v} vertices", scene.name);
            assert!(within(t, target_t, 0.03), "{}: {t} triangles", scene.name);
        }
    }

    #[test]
    fn the_textured_box_maps_its_checker_flat_on_every_face() {
        let scene = cornell_textured();
        assert_eq!((scene.textures.len(), scene.textures[0].rgba.len()), (1, 4 * 4 * 4));
        let tall = scene.object("tall-box").unwrap();
        let textured = |v: usize| scene.mesh.texture[v] == 0;
        let box_vertices = tall.first_vertex..tall.first_vertex + tall.vertex_count;
        assert!(box_vertices.clone().all(textured));
        assert_eq!((0..scene.mesh.vertex_count()).filter(|&v| textured(v)).count(), tall.vertex_count);
        // Moving along a side face by 0.5 m moves u by exactly one period.
        for v in box_vertices {
            let (p, n, uv) = (scene.mesh.positions[v], scene.mesh.normals[v], scene.mesh.uvs[v]);
            let expected = if n.y.abs() > 0.5 {
                glam::Vec2::new(p.x, p.z)
            } else {
                glam::Vec2::new(n.cross(Vec3::Y).dot(p), -p.y)
            };
            assert!(uv.abs_diff_eq(expected * 2.0, 1e-6));
        }
    }

    #[test]
    fn names_and_attribute_lengths() {
        let names: Vec<_> = scenes().into_iter().map(|s| s.name).collect();
        assert_eq!(names, ["cornell", "cornell-dense"]);
        for scene in scenes() {
            let m = &scene.mesh;
            assert_eq!(m.normals.len(), m.vertex_count());
            assert_eq!(m.albedo.len(), m.vertex_count());
            assert_eq!(m.indices.len() % 3, 0);
            assert!(m.indices.iter().all(|&i| (i as usize) < m.vertex_count()));
        }
    }

    #[test]
    fn normals_are_unit() {
        for scene in scenes() {
            for n in &scene.mesh.normals {
                assert!((n.length() - 1.0).abs() < 1e-5, "{n}");
            }
        }
    }

    #[test]
    fn winding_matches_normals() {
        for scene in scenes() {
            let m = &scene.mesh;
            for t in 0..m.triangle_count() {
                let [a, b, c] = m.triangle(t).map(|i| i as usize);
                let (pa, pb, pc) = (m.positions[a], m.positions[b], m.positions[c]);
                let face_normal = (pb - pa).cross(pc - pa);
                for i in [a, b, c] {
                    assert!(face_normal.dot(m.normals[i]) > 0.0, "triangle {t}");
                }
            }
        }
    }

    #[test]
    fn walls_face_in_and_boxes_face_out() {
        let scene = cornell(Density::Default);
        let room_center = Vec3::new(0.0, 1.0, 0.0);
        let centers = [(TALL_BOX.name, TALL_BOX.center), (SHORT_BOX.name, SHORT_BOX.center)];
        for name in &OBJECT_NAMES[..5] {
            for i in object_vertices(&scene, name) {
                let to_center = room_center - scene.mesh.positions[i];
                assert!(scene.mesh.normals[i].dot(to_center) > 0.0, "{name}");
            }
        }
        for (name, center) in centers {
            for i in object_vertices(&scene, name) {
                let from_center = scene.mesh.positions[i] - center;
                assert!(scene.mesh.normals[i].dot(from_center) > 0.0, "{name}");
            }
        }
    }

    #[test]
    fn positions_lie_in_the_room() {
        let (lo, hi) = (Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0));
        for scene in scenes() {
            for p in &scene.mesh.positions {
                let inside = p.cmpge(lo - 1e-5).all() && p.cmple(hi + 1e-5).all();
                assert!(inside, "{p}");
            }
            let b = scene.bounds();
            assert!(b.min.abs_diff_eq(lo, 1e-5) && b.max.abs_diff_eq(hi, 1e-5));
        }
    }

    #[test]
    fn objects_cover_all_triangles_once_in_order() {
        for scene in scenes() {
            let names: Vec<_> = scene.objects.iter().map(|o| o.name.as_str()).collect();
            assert_eq!(names, OBJECT_NAMES);
            let mut next = 0;
            for object in &scene.objects {
                assert_eq!(object.first_triangle, next, "{}", object.name);
                assert!(object.triangle_count > 0, "{}", object.name);
                next += object.triangle_count;
            }
            assert_eq!(next, scene.mesh.triangle_count());
        }
    }

    #[test]
    fn side_walls_are_coloured() {
        let scene = cornell(Density::Default);
        for i in object_vertices(&scene, "left-wall") {
            let c = scene.mesh.albedo[i];
            assert!(c.x > c.y && c.x > c.z, "left wall {c}");
        }
        for i in object_vertices(&scene, "right-wall") {
            let c = scene.mesh.albedo[i];
            assert!(c.y > c.x && c.y > c.z, "right wall {c}");
        }
        for name in ["floor", "ceiling", "back-wall", "tall-box", "short-box"] {
            assert!(object_vertices(&scene, name).iter().all(|&i| scene.mesh.albedo[i] == WHITE));
        }
    }

    /// The distinct horizontal normals of an object: the side faces of a box.
    fn side_axes(scene: &Scene, name: &str) -> Vec<Vec3> {
        let mut axes: Vec<Vec3> = Vec::new();
        for i in object_vertices(scene, name) {
            let n = scene.mesh.normals[i];
            if n.y.abs() < 1e-4 && !axes.iter().any(|a| a.abs_diff_eq(n, 1e-4)) {
                axes.push(n);
            }
        }
        axes
    }

    fn extent(scene: &Scene, vertices: &[usize], axis: Vec3) -> (f32, f32) {
        let d = vertices.iter().map(|&i| scene.mesh.positions[i].dot(axis));
        d.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
    }

    #[test]
    fn boxes_are_apart_and_clear_of_the_walls() {
        for scene in scenes() {
            let (tall, short) = (object_vertices(&scene, "tall-box"), object_vertices(&scene, "short-box"));
            // Both are prisms on the floor, so their footprints are apart iff some side
            // normal of either separates them (the separating axis theorem in 2D).
            let mut axes = side_axes(&scene, "tall-box");
            axes.extend(side_axes(&scene, "short-box"));
            assert_eq!(axes.len(), 8);
            let gap = |axis| {
                let ((a_lo, a_hi), (b_lo, b_hi)) =
                    (extent(&scene, &tall, axis), extent(&scene, &short, axis));
                (b_lo - a_hi).max(a_lo - b_hi)
            };
            let best = axes.iter().map(|&a| gap(a)).fold(f32::NEG_INFINITY, f32::max);
            assert!(best > 0.05, "the boxes are only {best} m apart");
            for i in tall.iter().chain(&short) {
                let p = scene.mesh.positions[*i];
                assert!(p.x.abs() < 0.95 && p.z.abs() < 0.95 && p.y < 1.95, "{p}");
                assert!(p.y >= 0.0, "{p}");
            }
        }
    }

    #[test]
    fn cells_are_roughly_square_and_uniform() {
        for scene in scenes() {
            let m = &scene.mesh;
            let (mut shortest, mut longest) = (f32::INFINITY, 0.0f32);
            // Each quad's first triangle (0, 1, 2) has its two sides as edges 0-1 and 1-2.
            for t in (0..m.triangle_count()).step_by(2) {
                let [a, b, c] = m.triangle(t).map(|i| m.positions[i as usize]);
                for side in [a.distance(b), b.distance(c)] {
                    shortest = shortest.min(side);
                    longest = longest.max(side);
                }
            }
            assert!(longest / shortest < 1.3, "{}: cells {shortest}..{longest}", scene.name);
        }
    }

    #[test]
    fn camera_sees_the_whole_opening() {
        let camera = cornell(Density::Default).camera;
        let view_projection = camera.view_projection(16.0 / 9.0);
        for (x, y) in [(-1.0, 0.0), (1.0, 0.0), (-1.0, 2.0), (1.0, 2.0)] {
            let clip = view_projection * Vec4::new(x, y, 1.0, 1.0);
            assert!(clip.w > 0.0);
            let ndc = clip.truncate() / clip.w;
            assert!(ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0, "({x}, {y}) at {ndc}");
            assert!((0.0..=1.0).contains(&ndc.z), "({x}, {y}) depth {}", ndc.z);
        }
    }

    #[test]
    fn light_hangs_under_the_ceiling_pointing_down() {
        let light = cornell(Density::Default).light;
        assert!(light.position.y < 2.0 && light.position.y > 1.5);
        assert!(light.direction.abs_diff_eq(Vec3::NEG_Y, 1e-6));
        assert!(light.inner_cone < light.outer_cone && light.outer_cone < std::f32::consts::FRAC_PI_2);
        assert_eq!(light.angular_falloff(Vec3::NEG_Y), 1.0);
    }
}
