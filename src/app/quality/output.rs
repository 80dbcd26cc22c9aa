//! Everything `compare` writes into `--out`: the table of every mode (`table.md`,
//! `table.csv`), the labelled grid of frames, each mode's FLIP heat map and the grid of
//! them, and the cost-against-error plot.
use super::measure::Measured;
use super::modes::{family, label, mode_name, slug, tag, visibility_name};
use super::plot::{self, Point};
use super::scores::Row;
use super::Truth;
use crate::app::output::write_png;
use crate::app::table::{Align, Cell, Table};
use crate::app::AppError;
use crate::chart::text as plot_text;
use crate::lightwave::settings::Mode;
use image::{Rgba, RgbaImage};
use std::path::{Path, PathBuf};

/// Bytes in MiB (1024² B), as the table's figure.
fn mib(bytes: u64) -> f64 {
    bytes as f64 / (1u64 << 20) as f64
}

/// Every mode's cost, memory and errors, one row each: `table.md` rounds for reading,
/// `table.csv` keeps more digits, the cost's clock apart, and the indirect map count
/// where the Markdown shows every shadow map.
fn results_table(results: &[(Measured, Row)]) -> Table {
    use Align::{Left, Right};
    let mut table = Table::new()
        .csv_column("variant")
        .column("Wave", "wave", Left)
        .column("Mode", "mode", Left)
        .column("Visibility", "visibility", Left)
        .csv_column("maps")
        .markdown_column("Shadow maps", Right)
        .column("Shadows", "shadows", Right)
        .column("ms / frame", "cost_ms", Right)
        .csv_column("cost_clock")
        .column("Memory (MiB)", "memory_mib", Right)
        .column("RMSE", "rmse", Right)
        .column("PSNR (dB)", "psnr_db", Right)
        .column("FLIP", "flip", Right)
        .column("Per-vertex rel. RMSE", "vertex_rel_rmse", Right)
        .column("vs own VPL reference", "visibility_rel_rmse", Right);
    for (m, r) in results {
        let s = &m.settings;
        // The reference's cost is CPU time, seconds rather than milliseconds: no decimals.
        let (cost, clock) = if s.mode == Mode::Reference {
            (format!("{:.0} (CPU)", m.cost_ms), "cpu")
        } else {
            (format!("{:.1}", m.cost_ms), "gpu")
        };
        let psnr = if r.psnr.is_finite() { format!("{:.2}", r.psnr) } else { "inf".into() };
        table.row([
            Cell::text(slug(s)),
            Cell::text(s.wave.as_str()),
            Cell::new(mode_name(s), s.mode.as_str()),
            Cell::text(visibility_name(s)),
            Cell::text(s.indirect_map_count()),
            Cell::text(s.shadow_map_count()),
            Cell::text(s.num_indirect_shadows()),
            Cell::new(cost, format!("{:.3}", m.cost_ms)),
            Cell::text(clock),
            Cell::fixed(mib(m.memory_bytes), 1, 3),
            Cell::fixed(r.rmse, 4, 6),
            Cell::new(psnr, format!("{:.3}", r.psnr)),
            Cell::fixed(r.flip, 4, 6),
            Cell::fixed(r.vertex_rel_rmse, 4, 6),
            Cell::fixed(r.visibility_rel_rmse, 4, 6),
        ]);
    }
    table
}

pub(super) fn markdown_table(results: &[(Measured, Row)]) -> String {
    results_table(results).markdown()
}

fn csv_table(results: &[(Measured, Row)]) -> String {
    results_table(results).csv()
}

/// Frames of one size side by side, `columns` per row, each under its label.
fn labelled_grid(panels: &[(String, RgbaImage)], columns: usize) -> RgbaImage {
    let (w, h) = panels[0].1.dimensions();
    let scale = (w / 320).max(1);
    let band = 15 * scale;
    let columns = columns.min(panels.len()).max(1) as u32;
    let rows = panels.len().div_ceil(columns as usize) as u32;
    let mut grid = RgbaImage::from_pixel(columns * w, rows * (h + band), plot_text::GRID_BACKGROUND);
    for (i, (text, img)) in panels.iter().enumerate() {
        let (x, y) = ((i as u32 % columns) * w, (i as u32 / columns) * (h + band));
        let label = plot_text::label_band(w, band, text, 11.0 * scale as f64);
        image::imageops::replace(&mut grid, &label, x as i64, y as i64);
        image::imageops::replace(&mut grid, img, x as i64, (y + band) as i64);
    }
    grid
}

/// A black–purple–orange–yellow ramp for values in [0, 1] (hand-made, magma-like).
fn heat_color(v: f32) -> Rgba<u8> {
    const STOPS: [[f32; 3]; 5] = [
        [0.0, 0.0, 4.0],
        [80.0, 18.0, 123.0],
        [183.0, 55.0, 121.0],
        [252.0, 137.0, 97.0],
        [252.0, 253.0, 191.0],
    ];
    let t = v.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f32;
    let c = |k: usize| (STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * f).round() as u8;
    Rgba([c(0), c(1), c(2), 255])
}

fn heat_map(map: &[f32], w: u32, h: u32) -> RgbaImage {
    RgbaImage::from_fn(w, h, |x, y| heat_color(map[(y * w + x) as usize]))
}

fn write_text(text: &str, path: &Path) -> Result<(), AppError> {
    std::fs::write(path, text).map_err(|e| AppError::Runtime(format!("writing {}: {e}", path.display())))
}

/// Creates `--out` and its `heat` folder before anything is rendered.
pub(super) fn create_out_dir(dir: &Path) -> Result<(), AppError> {
    std::fs::create_dir_all(dir.join("heat")).map_err(|e| {
        AppError::Input(format!("cannot create --out {}: {e} (choose a writable folder)", dir.display()))
    })
}

/// Images with their labels, for [`labelled_grid`].
type Labelled = Vec<(String, RgbaImage)>;

/// Writes each mode's FLIP map as a heat map; returns the labelled maps and the paths.
/// The VPL reference has one too when it is not itself the truth.
fn write_heat_maps(
    dir: &Path,
    results: &[(Measured, Row)],
    truth: Truth,
) -> Result<(Labelled, Vec<PathBuf>), AppError> {
    let (w, h) = results[0].0.image.dimensions();
    let (mut maps, mut written) = (Vec::new(), Vec::new());
    let scored = results.iter().filter(|(m, _)| truth == Truth::Path || m.settings.mode != Mode::Reference);
    for (m, r) in scored {
        let img = heat_map(&r.flip_map, w, h);
        let path = dir.join("heat").join(format!("{}.png", slug(&m.settings)));
        write_png(&img, &path)?;
        maps.push((format!("{}: FLIP {:.3}", label(&m.settings), r.flip), img));
        written.push(path);
    }
    Ok((maps, written))
}

fn plot_points(results: &[(Measured, Row)]) -> Vec<Point> {
    results
        .iter()
        .map(|(m, r)| Point {
            tag: tag(&m.settings),
            family: family(&m.settings),
            cost_ms: m.cost_ms,
            flip: r.flip,
            vertex_error: r.vertex_rel_rmse,
        })
        .collect()
}

/// Writes every output file; returns their paths. `truth_panel` leads the grid when the
/// truth is a picture of its own.
pub(super) fn write_outputs(
    dir: &Path,
    results: &[(Measured, Row)],
    truth: Truth,
    truth_panel: Option<(String, RgbaImage)>,
) -> Result<Vec<PathBuf>, AppError> {
    let (heat, mut written) = write_heat_maps(dir, results, truth)?;
    let mut frames: Labelled = truth_panel.into_iter().collect();
    frames.extend(results.iter().map(|(m, _)| (label(&m.settings), m.image.clone())));
    let plot = plot::cost_error_plot(&plot_points(results)).map_err(AppError::Runtime)?;
    let mut path = |name: &str| {
        let p = dir.join(name);
        written.push(p.clone());
        p
    };
    write_png(&labelled_grid(&frames, 4), &path("grid.png"))?;
    write_png(&labelled_grid(&heat, 4), &path("heatmaps.png"))?;
    write_png(&plot, &path("plot.png"))?;
    write_text(&markdown_table(results), &path("table.md"))?;
    write_text(&csv_table(results), &path("table.csv"))?;
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::quality::scores::Yardstick;
    use crate::lightwave::settings::RenderSettings;
    use glam::Vec3;

    #[test]
    fn heat_colors_run_from_black_to_pale_yellow() {
        assert_eq!(heat_color(0.0), Rgba([0, 0, 4, 255]));
        assert_eq!(heat_color(1.0), Rgba([252, 253, 191, 255]));
        assert_eq!(heat_color(2.0), heat_color(1.0));
        let lum = |c: Rgba<u8>| c[0] as u32 + c[1] as u32 + c[2] as u32;
        assert!((0..10).all(|i| lum(heat_color(i as f32 / 10.0)) < lum(heat_color((i + 1) as f32 / 10.0))));
    }

    #[test]
    fn tables_have_a_line_per_mode() {
        let s = RenderSettings { width: 2, height: 2, ..Default::default() };
        let m = |mode| Measured {
            settings: RenderSettings { mode, ..s.clone() },
            image: RgbaImage::new(2, 2),
            irradiance: vec![Vec3::ONE],
            cost_ms: 1.5,
            memory_bytes: 1 << 20,
        };
        let results: Vec<(Measured, Row)> = [Mode::Direct, Mode::Reference]
            .into_iter()
            .map(|mode| {
                let (a, b) = (m(mode), m(Mode::Reference));
                let row = Row::new(&a, &Yardstick::of(&b), &b);
                (a, row)
            })
            .collect();
        let csv = csv_table(&results);
        assert_eq!(csv.lines().count(), 3);
        assert_eq!(
            csv.lines().next(),
            Some(
                "variant,wave,mode,visibility,maps,shadows,cost_ms,cost_clock,memory_mib,rmse,psnr_db,flip,\
                 vertex_rel_rmse,visibility_rel_rmse"
            ),
            "tests/ground_truth.rs reads these columns"
        );
        assert!(csv.lines().all(|l| l.split(',').count() == 14), "{csv}");
        let md = markdown_table(&results);
        assert!(
            md.contains("| surface | reference | - | 1 | 0 | 2 (CPU) | 1.0 | 0.0000 | inf | 0.0000 | 0.0000 | 0.0000 |"),
            "{md}"
        );
    }
}
