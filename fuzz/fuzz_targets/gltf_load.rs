//! Fuzzes the glTF loader: any input is a `.gltf` or `.glb` with side files, and the
//! loader must answer it with a scene or one line naming the file, never a panic, a
//! hang or an allocation past its limits.
//!
//! Input layout: the main file's bytes, then any number of side files, each introduced
//! by `SEPARATOR`, its name (a relative URI, up to the next `\n`) and `\n`:
//!
//! ```text
//! {"asset":…,"buffers":[{"uri":"a.bin",…}]…}\n--file:a.bin\n<bytes of a.bin>
//! ```
//!
//! JSON cannot contain the separator outside a string (where a raw newline is not
//! allowed), so a .gltf seed splits where it was joined; `scripts/fuzz.sh` builds the
//! seeds this way from tests/gltf-corpus/ and assets/.
#![no_main]

use std::collections::HashMap;

use libfuzzer_sys::fuzz_target;
use lightwave::scene::gltf::{load_from_memory, LoadOptions, MAX_WORLD_EXTENT};
use lightwave::scene::{refine, Mesh, Scene};

const SEPARATOR: &[u8] = b"\n--file:";
const NAME: &str = "fuzz.gltf";

fuzz_target!(|data: &[u8]| {
    let mut parts = split(data);
    let main = parts.next().unwrap_or_default();
    let mut files = HashMap::new();
    for part in parts {
        let (name, bytes) = match part.iter().position(|&b| b == b'\n') {
            Some(i) => (&part[..i], &part[i + 1..]),
            None => (part, &[][..]),
        };
        files.insert(String::from_utf8_lossy(name).into_owned(), bytes.to_vec());
    }
    // Refinement is run below, where its output stays small: its cost is linear in what
    // it makes, up to refine::MAX_TRIANGLES (4 M triangles, seconds under the sanitizer,
    // which libFuzzer's 1 s timeout would call a hang), and a 16 KB file can ask for that.
    let options = LoadOptions { no_refine: true, ..Default::default() };
    match load_from_memory(NAME, main, &files, &options) {
        Err(e) => assert!(one_line(&e.message), "not one line naming the file: {e:?}"),
        Ok((mut scene, report)) => {
            for w in &report.warnings {
                assert!(one_line(w), "a warning that is not one line naming the file: {w:?}");
            }
            check(&scene);
            let Some(max_edge) = refine::default_max_edge(&scene.bounds()) else { return };
            if refined_estimate(&scene.mesh, max_edge) <= 100_000.0 {
                if let Ok((mesh, objects, _)) = refine::refine(&scene.mesh, &scene.objects, max_edge) {
                    (scene.mesh, scene.objects) = (mesh, objects);
                    check(&scene);
                }
            }
        }
    }
});

/// About how many triangles refinement makes: each is split until its edges are under
/// `max_edge`, about 2·(longest / max_edge)² pieces.
fn refined_estimate(mesh: &Mesh, max_edge: f32) -> f64 {
    let p = &mesh.positions;
    let longest = |t: &[u32]| {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| p[i as usize]);
        a.distance(b).max(b.distance(c)).max(c.distance(a))
    };
    mesh.indices.chunks_exact(3).map(|t| (2.0 * (longest(t) / max_edge).powi(2)).max(1.0) as f64).sum()
}

/// What the renderer relies on: finite geometry inside the limits, indices in range,
/// one attribute of each kind per vertex, a usable light and camera.
fn check(scene: &Scene) {
    let m = &scene.mesh;
    let n = m.vertex_count();
    assert!(m.triangle_count() > 0 && m.indices.len() % 3 == 0);
    assert!(m.indices.iter().all(|&i| (i as usize) < n), "an index out of range");
    assert!(m.normals.len() == n && m.albedo.len() == n);
    assert!(m.uvs.is_empty() || m.uvs.len() == n);
    assert!(m.texture.iter().all(|&t| t == u32::MAX || (t as usize) < scene.textures.len()));
    let inside = |p: glam::Vec3| p.is_finite() && p.abs().max_element() <= MAX_WORLD_EXTENT;
    assert!(m.positions.iter().all(|&p| inside(p)), "a position past the limits");
    assert!(m.normals.iter().all(|v| v.is_finite()) && m.albedo.iter().all(|v| v.is_finite()));
    let (l, c) = (&scene.light, &scene.camera);
    assert!(inside(l.position) && l.direction.is_finite() && l.intensity.is_finite(), "{l:?}");
    assert!(l.color.is_finite() && l.inner_cone <= l.outer_cone && l.outer_cone < 1.571, "{l:?}");
    // The target is where the view axis passes the scene's centre: within the
    // limit of the centre (as the camera is), not necessarily of the origin.
    assert!(inside(c.position) && c.target.is_finite() && c.up.is_finite(), "{c:?}");
    assert!(c.fov_y > 0.0 && c.fov_y < 3.15 && c.near > 0.0 && c.far > c.near, "{c:?}");
}

fn one_line(message: &str) -> bool {
    message.starts_with(NAME) && !message.contains(['\n', '\r'])
}

/// The pieces between separators (the first is the main file).
fn split(data: &[u8]) -> impl Iterator<Item = &[u8]> {
    let mut rest = Some(data);
    std::iter::from_fn(move || {
        let r = rest?;
        match r.windows(SEPARATOR.len()).position(|w| w == SEPARATOR) {
            Some(i) => {
                rest = Some(&r[i + SEPARATOR.len()..]);
                Some(&r[..i])
            }
            None => {
                rest = None;
                Some(r)
            }
        }
    })
}
