//! The integrated method's five shadow VPLs: on one shell, the pole and four
//! rays of one ring; picked by index in the volume wave, or among the VPLs a surface wave
//! actually made.
use super::params::{assert_valid, assert_valid_angle, WaveParams};
use super::rays::{ray_index, rays, vpl_index};
use super::{Lobe, Vpl};
use crate::scene::SpotLight;
use glam::Vec3;

/// The ring nearest θ = 45° (1-based); ties go to the lower ring, because
/// `min_by_key` keeps the first of equal keys.
fn ring_nearest_45(angle_deg: u32) -> u32 {
    (1..=90 / angle_deg).min_by_key(|ring| (ring * angle_deg).abs_diff(45)).unwrap_or(1)
}

/// The shell the integrated method's VPLs sit on: the innermost, k = 1.
///
/// *Interpretation*, changed from the "middle shell" we first read into the thesis: the reach R is the distance
/// to the scene's farthest corner, so from the middle shell outwards most VPLs lie
/// outside a closed room, where their maps see only the walls' backs and the room goes
/// uniformly dark. The innermost shell carries the most power (w_1 = 1, w_k = e^{-λ(k-1)})
/// and sits where the light actually is, so its shadows are the ones that matter.
pub const INTEGRATED_SHELL: u32 = 1;

/// The 5 VPLs of the "integrated" indirect shadows (*interpretation*): on
/// [`INTEGRATED_SHELL`], the pole ray, then the four rays on the ring nearest 45° at
/// azimuths 0°, 90°, 180°, 270°. Indices into [`generate_wave`](super::generate_wave)'s
/// order. Because a divides 90, those four azimuths are always exact ray azimuths.
///
/// # Panics
/// If `params` do not [validate](WaveParams::validate).
pub fn integrated_shadow_vpls(params: &WaveParams) -> [usize; 5] {
    assert_valid(params);
    let (a, k_count) = (params.angle_deg, params.vpls_per_ray);
    let shell = INTEGRATED_SHELL;
    let ring = ring_nearest_45(a);
    let side = |phi: u32| vpl_index(ray_index(a, ring, phi / a), shell, k_count);
    [vpl_index(0, shell, k_count), side(0), side(90), side(180), side(270)]
}

/// The integrated method's 5 VPLs in a wave that may lack some rays (the surface wave
/// traces only lit rays, and a ray that leaves the scene makes no VPL): for each of the
/// five rays [`integrated_shadow_vpls`] names, the VPL on [`INTEGRATED_SHELL`] of that ray,
/// or, where it has none, the one on that shell whose ray is nearest in direction.
/// Indices into `vpls`; empty when no VPL is on that shell. For the volume wave, which has
/// every ray, this is exactly [`integrated_shadow_vpls`].
pub fn integrated_shadow_vpls_among(vpls: &[Vpl], light: &SpotLight, angle_deg: u32) -> Vec<usize> {
    assert_valid_angle(angle_deg);
    let rays = rays(light, angle_deg);
    let on_shell: Vec<usize> = (0..vpls.len()).filter(|&i| vpls[i].shell() == INTEGRATED_SHELL).collect();
    let ring = integrated_ring(vpls, &on_shell, angle_deg);
    let side = |phi: u32| ray_index(angle_deg, ring, phi / angle_deg);
    let wanted = [0, side(0), side(90), side(180), side(270)];
    let nearest = |target: usize| {
        let along = rays[target].direction;
        on_shell.iter().copied().max_by(|&a, &b| {
            let cos = |i: usize| rays[vpls[i].ray()].direction.dot(along);
            cos(a).total_cmp(&cos(b)).then(b.cmp(&a)) // ties: the lower index
        })
    };
    wanted.iter().filter_map(|&target| nearest(target)).collect()
}

/// The ring the four side VPLs of the integrated method come from. The volume wave's:
/// the ring nearest 45°. The surface wave's: the ring nearest 45° whose four rays first
/// land on surfaces that face the way the pole's landing faces (within 10°), so that
/// the five maps, which share one frame (shadows.rs), all look out of the same kind of
/// surface (in the Cornell box: the floor, from the 25° ring, where the 45° ring lands
/// on four walls that face each other); the ring nearest 45° where no ring does.
fn integrated_ring(vpls: &[Vpl], on_shell: &[usize], angle_deg: u32) -> u32 {
    let nearest_45 = ring_nearest_45(angle_deg);
    let landed = |ray: usize| on_shell.iter().map(|&i| &vpls[i]).find(|v| v.ray() == ray);
    let Some(pole) = landed(0).filter(|v| v.lobe() == Lobe::Lambertian) else { return nearest_45 };
    let faces_like_the_pole =
        |ray: usize| landed(ray).is_some_and(|v| v.direction().dot(pole.direction()) > 0.985);
    let mut rings: Vec<u32> = (1..=90 / angle_deg).collect();
    rings.sort_by_key(|ring| ((ring * angle_deg).abs_diff(45), *ring));
    rings
        .into_iter()
        .find(|&ring| {
            [0, 90, 180, 270]
                .iter()
                .all(|phi| faces_like_the_pole(ray_index(angle_deg, ring, phi / angle_deg)))
        })
        .unwrap_or(nearest_45)
}

/// The integrated method's in-between VPLs, pair-major: for each pair (i, j) of the
/// `mapped` VPLs (i < j), the S + 2 VPLs at t = s / (S + 1), s = 0..=S + 1. The ends are
/// the pair's own VPLs; the ones between are the VPLs the wave itself would have made
/// on a ray between the two, so a step stands for light that is really there:
/// - the ray's direction from the light steps along the great circle from one VPL's to
///   the other's (`slerp`), not along the chord between them, which runs nearer the
///   light than any VPL of the wave and, for the surface wave, through whatever stands
///   between two landings (a box between two floor VPLs);
/// - `land` says where that ray puts its VPL: the volume wave's on the shell between the
///   two radii, facing out along the ray; the surface wave's where the ray lands,
///   facing out of that surface (none if it leaves the scene: that step then carries
///   no light);
/// - the intensity is the ends' mixed by t: what a step weighs is only relative.
pub fn in_between_vpls(
    vpls: &[Vpl],
    mapped: &[usize],
    steps: u32,
    light_position: Vec3,
    land: impl Fn(Vec3, f32) -> Option<(Vec3, Vec3)>,
) -> Vec<Vpl> {
    let mut out = Vec::new();
    for i in 0..mapped.len() {
        for j in i + 1..mapped.len() {
            let (a, b) = (&vpls[mapped[i]], &vpls[mapped[j]]);
            out.push(*a);
            for s in 1..=steps {
                let t = s as f32 / (steps + 1) as f32;
                out.push(in_between(a, b, t, light_position, &land));
            }
            out.push(*b);
        }
    }
    out
}

/// The VPL a fraction `t` of the way from `a` to `b`, as [`in_between_vpls`] places it.
fn in_between(
    a: &Vpl,
    b: &Vpl,
    t: f32,
    light_position: Vec3,
    land: &impl Fn(Vec3, f32) -> Option<(Vec3, Vec3)>,
) -> Vpl {
    let (to_a, to_b) = (a.position() - light_position, b.position() - light_position);
    let direction = slerp(to_a.normalize_or_zero(), to_b.normalize_or_zero(), t);
    let radius = to_a.length() * (1.0 - t) + to_b.length() * t;
    let intensity = a.radiant_intensity() * (1.0 - t) + b.radiant_intensity() * t;
    match land(direction, radius) {
        Some((position, normal)) => Vpl::with_lobe(position, normal, intensity, a.shell(), a.ray(), a.lobe()),
        None => Vpl::with_lobe(light_position, direction, Vec3::ZERO, a.shell(), a.ray(), a.lobe()),
    }
}

/// Spherical interpolation between unit vectors (linear where they nearly coincide).
fn slerp(a: Vec3, b: Vec3, t: f32) -> Vec3 {
    let angle = a.dot(b).clamp(-1.0, 1.0).acos();
    if angle < 1e-4 {
        return a.lerp(b, t).normalize_or(a);
    }
    ((a * ((1.0 - t) * angle).sin() + b * (t * angle).sin()) / angle.sin()).normalize_or(a)
}
