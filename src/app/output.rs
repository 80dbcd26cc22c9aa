//! Pictures the commands write: nothing half-written is ever left at a path.
use super::AppError;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The output file. Its directory is probed with a temporary file beside it before any
/// rendering, so an unwritable path fails at once; the picture is written to that
/// temporary file when it is complete and renamed over the path. The temporary file
/// exists only for the milliseconds of that write, not for the render before it, so
/// a command killed while rendering (Ctrl-C, SIGTERM: no destructor runs) leaves
/// nothing behind. Whatever ends the write early (an error, a panic unwinding) drops
/// this and removes the temporary file: nothing half-written is left, and a picture
/// already at the path is untouched.
pub struct OutputFile {
    path: PathBuf,
    temp: PathBuf,
}

impl OutputFile {
    pub fn create(path: &Path) -> Result<OutputFile, AppError> {
        if path.extension().and_then(|e| e.to_str()).map(|e| e.eq_ignore_ascii_case("png")) != Some(true) {
            return Err(AppError::Input(format!("--out {} must end in .png", path.display())));
        }
        let mut name = path.file_name().unwrap_or_default().to_os_string();
        name.push(format!(".partial-{}", std::process::id()));
        let output = OutputFile { path: path.to_owned(), temp: path.with_file_name(name) };
        // The probe is removed when `output` drops, which also covers an error here.
        output.open_temp().map_err(|e| {
            AppError::Input(format!("cannot write --out {}: {e} (choose a writable path)", path.display()))
        })?;
        std::fs::remove_file(&output.temp)
            .map_err(|e| AppError::Runtime(format!("{}: {e}", output.temp.display())))?;
        Ok(output)
    }

    fn open_temp(&self) -> std::io::Result<std::fs::File> {
        std::fs::File::create(&self.temp)
    }

    pub fn write_png(self, image: &image::RgbaImage) -> Result<(), AppError> {
        let rgb = image::DynamicImage::ImageRgba8(image.clone()).to_rgb8();
        let result = self.open_temp().map_err(|e| e.to_string()).and_then(|file| {
            let mut writer = std::io::BufWriter::new(file);
            rgb.write_to(&mut writer, image::ImageFormat::Png)
                .map_err(|e| e.to_string())
                .and_then(|_| writer.flush().map_err(|e| e.to_string()))
                .and_then(|_| std::fs::rename(&self.temp, &self.path).map_err(|e| e.to_string()))
        });
        result.map_err(|e| AppError::Runtime(format!("writing {}: {e}", self.path.display())))
    }
}

/// Writes `image` to `path` (a `.png`) as [`OutputFile`] does: whole, or not at all.
pub fn write_png(image: &image::RgbaImage, path: &Path) -> Result<(), AppError> {
    OutputFile::create(path)?.write_png(image)
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        // After a successful rename there is no temporary file left, and this does nothing.
        let _ = std::fs::remove_file(&self.temp);
    }
}
