//! The modes `compare` renders, and their names: in file names ([`slug`]), in the table,
//! on the grid's panels and in the plot.
use super::plot::Family;
use crate::lightwave::settings::{Mode, RenderSettings, Visibility, Wave};

/// The modes compared, cheapest first within each family; the reference comes last.
pub fn variants(base: &RenderSettings, quick: bool) -> Vec<RenderSettings> {
    // S = 0 is the thesis's "why not just use 5 shadows?": the five maps alone.
    let (maps, steps): (&[u32], &[u32]) =
        if quick { (&[5], &[2]) } else { (&[1, 5, 10, 20], &[0, 2, 6, 10]) };
    let with = |mode, n, s, visibility| RenderSettings {
        mode,
        indirect_shadow_maps: n,
        steps: s,
        visibility,
        ..base.clone()
    };
    let mut all = vec![
        with(Mode::Direct, 0, 0, Visibility::Global),
        with(Mode::IndirectNoShadows, 0, 0, Visibility::Global),
    ];
    for visibility in [Visibility::Global, Visibility::Clustered] {
        all.extend(maps.iter().map(|&n| with(Mode::Accurate, n, 0, visibility)));
        all.extend(steps.iter().map(|&s| with(Mode::Integrated, 0, s, visibility)));
    }
    all.push(with(Mode::Reference, 0, 0, Visibility::Global));
    all
}

pub(super) fn has_shadows(s: &RenderSettings) -> bool {
    matches!(s.mode, Mode::Accurate | Mode::Integrated)
}

pub(super) fn clustered(s: &RenderSettings) -> bool {
    has_shadows(s) && s.visibility == Visibility::Clustered
}

/// A file-name-safe name: `surface-accurate-n20`, `volume-integrated-s2-clustered`, …
pub fn slug(s: &RenderSettings) -> String {
    let base = match s.mode {
        Mode::Accurate => format!("accurate-n{}", s.indirect_shadow_maps),
        Mode::Integrated => format!("integrated-s{}", s.steps),
        m => m.as_str().to_owned(),
    };
    let wave = s.wave.as_str();
    if clustered(s) {
        format!("{wave}-{base}-clustered")
    } else {
        format!("{wave}-{base}")
    }
}

/// The mode as the table names it: `accurate N=20`, `integrated S=2`, …
pub(super) fn mode_name(s: &RenderSettings) -> String {
    match s.mode {
        Mode::Accurate => format!("accurate N={}", s.indirect_shadow_maps),
        Mode::Integrated => format!("integrated S={}", s.steps),
        m => m.as_str().to_owned(),
    }
}

pub(super) fn visibility_name(s: &RenderSettings) -> &'static str {
    match (has_shadows(s), s.visibility) {
        (false, _) => "-",
        (true, Visibility::Global) => "global",
        (true, Visibility::Clustered) => "clustered",
    }
}

/// A panel's label: the wave, then the mode and its parameters.
pub(super) fn label(s: &RenderSettings) -> String {
    let wave = match s.wave {
        Wave::Surface => "Surface",
        Wave::Volume => "Volume",
    };
    format!("{wave}: {}", mode_label(s))
}

fn mode_label(s: &RenderSettings) -> String {
    let shadows = s.num_indirect_shadows();
    let prefix = if clustered(s) { "clustered " } else { "" };
    match s.mode {
        Mode::Direct => "direct only".into(),
        Mode::IndirectNoShadows => "indirect, no shadows".into(),
        Mode::Accurate => format!("{prefix}accurate N={} ({shadows} shadows)", s.indirect_shadow_maps),
        Mode::Integrated => format!("{prefix}integrated S={} ({shadows} shadows)", s.steps),
        Mode::Reference => "reference: ray-cast visibility".into(),
    }
}

/// A short tag for the plot: S:D, S:NS, V:A20, S:CI6, V:REF (S surface, V volume).
pub(super) fn tag(s: &RenderSettings) -> String {
    let c = if clustered(s) { "C" } else { "" };
    let mode = match s.mode {
        Mode::Direct => "D".into(),
        Mode::IndirectNoShadows => "NS".into(),
        Mode::Accurate => format!("{c}A{}", s.indirect_shadow_maps),
        Mode::Integrated => format!("{c}I{}", s.steps),
        Mode::Reference => "REF".into(),
    };
    let wave = match s.wave {
        Wave::Surface => "S",
        Wave::Volume => "V",
    };
    format!("{wave}:{mode}")
}

pub(super) fn family(s: &RenderSettings) -> Family {
    match (s.mode, clustered(s)) {
        (Mode::Direct | Mode::IndirectNoShadows, _) => Family::Baseline,
        (Mode::Accurate, false) => Family::Accurate,
        (Mode::Accurate, true) => Family::ClusteredAccurate,
        (Mode::Integrated, false) => Family::Integrated,
        (Mode::Integrated, true) => Family::ClusteredIntegrated,
        (Mode::Reference, _) => Family::Reference,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_full_comparison_has_every_mode_and_the_reference_last() {
        let all = variants(&RenderSettings::default(), false);
        let slugs: Vec<String> = all.iter().map(slug).collect();
        assert_eq!(slugs.len(), 2 + 2 * 8 + 1);
        for s in [
            "direct",
            "indirect-no-shadows",
            "accurate-n1",
            "accurate-n20",
            "integrated-s0",
            "integrated-s10",
        ] {
            assert!(slugs.contains(&format!("surface-{s}")), "{s}");
        }
        assert!(slugs.contains(&"surface-integrated-s6-clustered".to_string()));
        assert_eq!(slugs.last().unwrap(), "surface-reference");
        assert_eq!(variants(&RenderSettings::default(), true).len(), 7);
    }
}
