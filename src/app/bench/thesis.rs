//! The thesis's results tables, transcribed from the thesis defence ("Results" and "Scene
//! Complexity" slides): each row's parameters, as the thesis states them, and its GTX 465
//! FPS. One table per constant, rows in the thesis's order, labels the thesis's own cells.
use crate::lightwave::settings::Mode;

/// The thesis's two scene sizes, and the built-in scene that matches each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ThesisScene {
    /// 6565 vertices / 3249 triangles: `cornell`.
    Small,
    /// 65542 vertices / 32418 triangles: `cornell-dense`.
    Dense,
}

impl ThesisScene {
    pub fn builtin(self) -> &'static str {
        match self {
            ThesisScene::Small => "cornell",
            ThesisScene::Dense => "cornell-dense",
        }
    }
    /// The thesis's "vertices/triangles" scene cell.
    pub fn thesis_label(self) -> &'static str {
        match self {
            ThesisScene::Small => "6565/3249",
            ThesisScene::Dense => "65542/32418",
        }
    }
}

/// What a table varies, i.e. what its plot's x axis is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Param {
    Angle,
    VplsPerRay,
    /// Screen width (the height follows at 16:9).
    Width,
    IndirectMaps,
    Steps,
    /// No single parameter (the scene-complexity tables): the row number.
    Row,
}

impl Param {
    pub fn axis_label(self) -> &'static str {
        match self {
            Param::Angle => "Angle between VPL rays (°)",
            Param::VplsPerRay => "VPLs per ray",
            Param::Width => "Screen width (px, the thesis's size)",
            Param::IndirectMaps => "Indirect shadow maps",
            Param::Steps => "numSteps",
            Param::Row => "Row",
        }
    }
}

/// One row of a thesis table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThesisRow {
    /// The thesis's cell that names the row (its method, or the value the table varies).
    pub label: &'static str,
    pub scene: ThesisScene,
    pub mode: Mode,
    pub width: u32,
    pub height: u32,
    pub angle: u32,
    pub vpls_per_ray: u32,
    /// Accurate: the number of indirect shadow maps ("#Indirect SM's").
    pub maps: u32,
    /// Integrated: NumSteps.
    pub steps: u32,
    /// The thesis's total VPL count for the row (0 where the mode has no VPLs).
    pub vpls: usize,
    /// The thesis's FPS on the GTX 465.
    pub fps: f64,
}

/// A thesis results table.
#[derive(Clone, Copy, Debug)]
pub struct ThesisTable {
    /// As `--table` names it.
    pub id: &'static str,
    pub title: &'static str,
    pub param: Param,
    pub rows: &'static [ThesisRow],
}

const S: ThesisScene = ThesisScene::Small;
const D: ThesisScene = ThesisScene::Dense;

/// An accurate-shadows row at 5 VPLs per ray unless stated.
#[allow(clippy::too_many_arguments)]
const fn acc(
    label: &'static str,
    scene: ThesisScene,
    (width, height): (u32, u32),
    angle: u32,
    vpls_per_ray: u32,
    maps: u32,
    vpls: usize,
    fps: f64,
) -> ThesisRow {
    ThesisRow {
        label,
        scene,
        mode: Mode::Accurate,
        width,
        height,
        angle,
        vpls_per_ray,
        maps,
        steps: 0,
        vpls,
        fps,
    }
}

/// An integrated-shadows row (5 VPLs per ray).
const fn int(
    label: &'static str,
    scene: ThesisScene,
    (width, height): (u32, u32),
    angle: u32,
    steps: u32,
    vpls: usize,
    fps: f64,
) -> ThesisRow {
    ThesisRow {
        label,
        scene,
        mode: Mode::Integrated,
        width,
        height,
        angle,
        vpls_per_ray: 5,
        maps: 5,
        steps,
        vpls,
        fps,
    }
}

/// A row of another mode at the defaults (1280×720, a = 5, K = 5).
const fn other(label: &'static str, scene: ThesisScene, mode: Mode, vpls: usize, fps: f64) -> ThesisRow {
    ThesisRow {
        label,
        scene,
        mode,
        width: 1280,
        height: 720,
        angle: 5,
        vpls_per_ray: 5,
        maps: 0,
        steps: 0,
        vpls,
        fps,
    }
}

const HD: (u32, u32) = (1280, 720);
const NHD: (u32, u32) = (640, 360);

pub const TABLE_5_1: ThesisTable = ThesisTable {
    id: "5.1",
    title: "Varying the Angle Between VPL Rays (Impact on FPS)",
    param: Param::Angle,
    rows: &[
        acc("5", S, HD, 5, 5, 20, 6485, 55.0),
        acc("10", S, HD, 10, 5, 20, 1625, 65.0),
        acc("30", S, HD, 30, 5, 20, 185, 84.0),
        acc("45", S, HD, 45, 5, 20, 85, 95.0),
        acc("90", S, HD, 90, 5, 20, 25, 100.0),
    ],
};

pub const TABLE_5_2: ThesisTable = ThesisTable {
    id: "5.2",
    title: "Varying the Number of VPL's Per Ray (Impact on FPS)",
    param: Param::VplsPerRay,
    rows: &[
        acc("5", S, HD, 5, 5, 20, 6485, 55.0),
        acc("4", S, HD, 5, 4, 20, 5188, 56.0),
        acc("3", S, HD, 5, 3, 20, 3891, 61.0),
        acc("2", S, HD, 5, 2, 20, 2594, 62.0),
        acc("1", S, HD, 5, 1, 20, 1297, 78.0),
        acc("6", S, HD, 5, 6, 20, 7782, 52.0),
    ],
};

pub const TABLE_5_3: ThesisTable = ThesisTable {
    id: "5.3",
    title: "Varying the Resolution Size. (Impact on FPS)",
    param: Param::Width,
    rows: &[
        acc("1280x720", S, (1280, 720), 5, 5, 20, 6485, 55.0),
        acc("1120x630", S, (1120, 630), 5, 5, 20, 6485, 82.0),
        acc("960x540", S, (960, 540), 5, 5, 20, 6485, 104.0),
        acc("800x450", S, (800, 450), 5, 5, 20, 6485, 119.0),
        acc("640x360", S, (640, 360), 5, 5, 20, 6485, 133.0),
        acc("1440x810", S, (1440, 810), 5, 5, 20, 6485, 42.0),
    ],
};

pub const TABLE_5_4: ThesisTable = ThesisTable {
    id: "5.4",
    title: "Varying the Number of Indirect Shadow Maps (Impact on FPS)",
    param: Param::IndirectMaps,
    rows: &[
        acc("20", S, HD, 5, 5, 20, 6485, 55.0),
        acc("15", S, HD, 5, 5, 15, 6485, 87.0),
        acc("10", S, HD, 5, 5, 10, 6485, 106.0),
        acc("5", S, HD, 5, 5, 5, 6485, 128.0),
        acc("1", S, HD, 5, 5, 1, 6485, 157.0),
        acc("0", S, HD, 5, 5, 0, 6485, 161.0),
    ],
};

pub const TABLE_5_11: ThesisTable = ThesisTable {
    id: "5.11",
    title: "1280x720, 6485 VPL's, Resulting FPS and number of shadows from adjusting the number of steps",
    param: Param::Steps,
    rows: &[
        int("2", S, HD, 5, 2, 6485, 81.0),
        int("4", S, HD, 5, 4, 6485, 60.0),
        int("6", S, HD, 5, 6, 6485, 48.0),
        int("10", S, HD, 5, 10, 6485, 34.0),
    ],
};

pub const TABLE_5_12: ThesisTable = ThesisTable {
    id: "5.12",
    title: "640x360, 6485 VPL's, Resulting FPS from reduced resolution and adjusting number of steps",
    param: Param::Steps,
    rows: &[
        int("2", S, NHD, 5, 2, 6485, 137.0),
        int("6", S, NHD, 5, 6, 6485, 107.0),
        int("10", S, NHD, 5, 10, 6485, 89.0),
    ],
};

pub const TABLE_5_13: ThesisTable = ThesisTable {
    id: "5.13",
    title: "1280x720, 185 VPL's, 30 degree angle, Resulting FPS from reduced VPL count and adjusting number of steps",
    param: Param::Steps,
    rows: &[int("2", S, HD, 30, 2, 185, 150.0), int("6", S, HD, 30, 6, 185, 65.0), int("10", S, HD, 30, 10, 185, 42.0)],
};

/// "Scene Complexity — Accurate Shadows": the same eight rows on both scene sizes.
pub const COMPLEXITY_ACCURATE: ThesisTable = ThesisTable {
    id: "complexity-accurate",
    title: "Scene Complexity: Accurate Shadows",
    param: Param::Row,
    rows: &[
        acc("Default Method", S, HD, 5, 5, 20, 6485, 15.0),
        other("Indirect Lighting w/out indirect shadows", S, Mode::IndirectNoShadows, 6485, 43.0),
        acc("Indirect Lighting w/ 15 indirect shadows", S, HD, 5, 5, 15, 6485, 20.0),
        acc("Indirect Lighting w/ 10 indirect shadows", S, HD, 5, 5, 10, 6485, 25.0),
        other("Direct Lighting ONLY", S, Mode::Direct, 0, 502.0),
        acc("30 Degree Angle Between VPL Rays", S, HD, 30, 5, 20, 185, 70.0),
        acc("Reduction down to 1 VPL Per Ray", S, HD, 5, 1, 20, 1297, 44.0),
        acc("Resolution Reduction 640x360", S, NHD, 5, 5, 20, 6485, 18.0),
        acc("Default Method", D, HD, 5, 5, 20, 6485, 1.0),
        other("Indirect Lighting w/out indirect shadows", D, Mode::IndirectNoShadows, 6485, 5.0),
        acc("Indirect Lighting w/ 15 indirect shadows", D, HD, 5, 5, 15, 6485, 2.0),
        acc("Indirect Lighting w/ 10 indirect shadows", D, HD, 5, 5, 10, 6485, 3.0),
        other("Direct Lighting ONLY", D, Mode::Direct, 0, 173.0),
        acc("30 Degree Angle Between VPL Rays", D, HD, 30, 5, 20, 185, 26.0),
        acc("Reduction down to 1 VPL Per Ray", D, HD, 5, 1, 20, 1297, 8.0),
        acc("Resolution Reduction 640x360", D, NHD, 5, 5, 20, 6485, 1.0),
    ],
};

/// "Scene Complexity — Integrated Shadows": NumSteps × (resolution, VPL count) per scene.
pub const COMPLEXITY_INTEGRATED: ThesisTable = ThesisTable {
    id: "complexity-integrated",
    title: "Scene Complexity: Integrated Shadows",
    param: Param::Row,
    rows: &[
        int("2", S, HD, 5, 2, 6485, 28.0),
        int("6", S, HD, 5, 6, 6485, 23.0),
        int("10", S, HD, 5, 10, 6485, 20.0),
        int("2", S, HD, 30, 2, 185, 137.0),
        int("6", S, HD, 30, 6, 185, 63.0),
        int("10", S, HD, 30, 10, 185, 42.0),
        int("2", S, NHD, 5, 2, 6485, 31.0),
        int("6", S, NHD, 5, 6, 6485, 30.0),
        int("10", S, NHD, 5, 10, 6485, 29.0),
        int("2", D, HD, 5, 2, 6485, 3.0),
        int("6", D, HD, 5, 6, 6485, 3.0),
        int("10", D, HD, 5, 10, 6485, 3.0),
        int("2", D, HD, 30, 2, 185, 58.0),
        int("6", D, HD, 30, 6, 185, 39.0),
        int("10", D, HD, 30, 10, 185, 30.0),
        int("2", D, NHD, 5, 2, 6485, 3.0),
        int("6", D, NHD, 5, 6, 6485, 3.0),
        int("10", D, NHD, 5, 10, 6485, 3.0),
    ],
};

/// Every thesis table, in the thesis's order (`--table all` adds `shape` after them).
pub const THESIS_TABLES: [ThesisTable; 9] = [
    TABLE_5_1,
    TABLE_5_2,
    TABLE_5_3,
    TABLE_5_4,
    TABLE_5_11,
    TABLE_5_12,
    TABLE_5_13,
    COMPLEXITY_ACCURATE,
    COMPLEXITY_INTEGRATED,
];

pub fn find(id: &str) -> Option<&'static ThesisTable> {
    THESIS_TABLES.iter().find(|t| t.id == id)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lightwave::vpl::vpl_count;

    #[test]
    fn every_row_states_the_vpl_count_our_wave_makes() {
        for table in &THESIS_TABLES {
            for row in table.rows {
                let ours = if row.mode.has_indirect() { vpl_count(row.angle, row.vpls_per_ray) } else { 0 };
                assert_eq!(ours, row.vpls, "table {} row {}", table.id, row.label);
            }
        }
    }

    #[test]
    fn the_tables_keep_the_thesis_row_counts_and_first_rows() {
        let counts: Vec<usize> = THESIS_TABLES.iter().map(|t| t.rows.len()).collect();
        assert_eq!(counts, [5, 6, 6, 6, 4, 3, 3, 16, 18]);
        for t in &THESIS_TABLES[..4] {
            assert_eq!(t.rows[0].fps, 55.0, "the accurate default row of {}", t.id);
        }
        assert_eq!(find("5.13").unwrap().rows[0].fps, 150.0);
        assert!(find("5.5").is_none());
    }
}
