//! The truth's picture: linear radiance per pixel, written as PFM for lossless comparison
//! and as sRGB8 the way the raster's R8G8B8A8_SRGB attachment stores it.
use glam::Vec3;
use std::io::{self, BufWriter, Read, Write};
use std::path::Path;

/// Linear RGB radiance (exposure 1), row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct HdrImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
}

/// The sRGB transfer function applied to a linear value, clamped to [0, 1] and rounded
/// to the nearest 8-bit code, as an sRGB attachment stores a shader's output. NaN is 0.
pub fn srgb_encode(linear: f32) -> u8 {
    if linear.is_nan() {
        return 0;
    }
    let c = linear.clamp(0.0, 1.0);
    let encoded = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (encoded * 255.0).round() as u8
}

impl HdrImage {
    /// The pixel at column `x`, row `y` (from the top).
    pub fn pixel(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize]
    }

    /// sRGB-encoded, clamped, alpha 255.
    pub fn to_srgb8(&self) -> image::RgbaImage {
        image::RgbaImage::from_fn(self.width, self.height, |x, y| {
            let p = self.pixel(x, y);
            image::Rgba([srgb_encode(p.x), srgb_encode(p.y), srgb_encode(p.z), 255])
        })
    }

    /// Portable float map: "PF", the size, a negative scale for little-endian data, then
    /// RGB f32 triples with the bottom row first (the format's order).
    pub fn write_pfm(&self, path: impl AsRef<Path>) -> io::Result<()> {
        let mut out = BufWriter::new(std::fs::File::create(path)?);
        write!(out, "PF\n{} {}\n-1.0\n", self.width, self.height)?;
        for row in self.pixels.chunks(self.width.max(1) as usize).rev() {
            for p in row {
                for c in p.to_array() {
                    out.write_all(&c.to_le_bytes())?;
                }
            }
        }
        out.flush()
    }

    /// Reads a colour PFM ("PF") of either byte order back into top-down rows.
    pub fn read_pfm(path: impl AsRef<Path>) -> io::Result<HdrImage> {
        let mut bytes = Vec::new();
        std::fs::File::open(path)?.read_to_end(&mut bytes)?;
        let mut header = Header { bytes: &bytes, at: 0 };
        if header.token()? != "PF" {
            return Err(invalid("not a colour PFM (expected \"PF\")"));
        }
        let width: u32 = header.parse()?;
        let height: u32 = header.parse()?;
        let scale: f32 = header.parse()?;
        // Exactly one whitespace byte separates the scale from the data.
        let data = bytes.get(header.at + 1..).ok_or_else(|| invalid("no pixel data"))?;
        let expected = width as usize * height as usize * 12;
        if data.len() != expected {
            return Err(invalid(&format!("{} data bytes, expected {expected}", data.len())));
        }
        let value = |b: &[u8]| {
            let b = [b[0], b[1], b[2], b[3]];
            if scale < 0.0 {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            }
        };
        let bottom_up: Vec<Vec3> = data
            .chunks_exact(12)
            .map(|p| Vec3::new(value(&p[0..4]), value(&p[4..8]), value(&p[8..12])))
            .collect();
        let pixels = bottom_up.chunks(width.max(1) as usize).rev().flatten().copied().collect();
        Ok(HdrImage { width, height, pixels })
    }
}

fn invalid(why: &str) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, format!("PFM: {why}"))
}

/// Whitespace-separated tokens of a PFM header; `at` is just past the last token read.
struct Header<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Header<'_> {
    fn token(&mut self) -> io::Result<&str> {
        let rest = &self.bytes[self.at..];
        let start =
            rest.iter().position(|b| !b.is_ascii_whitespace()).ok_or_else(|| invalid("short header"))?;
        let len = rest[start..].iter().position(|b| b.is_ascii_whitespace()).unwrap_or(rest.len() - start);
        self.at += start + len;
        std::str::from_utf8(&rest[start..start + len]).map_err(|_| invalid("header is not text"))
    }

    fn parse<T: std::str::FromStr>(&mut self) -> io::Result<T> {
        let token = self.token()?;
        token.parse().map_err(|_| invalid(&format!("bad header field {token:?}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_encoding_of_known_values() {
        assert_eq!(srgb_encode(0.0), 0);
        assert_eq!(srgb_encode(1.0), 255);
        assert_eq!(srgb_encode(0.5), 188); // 1.055·0.5^(1/2.4) − 0.055 = 0.7354 → 187.5
        assert_eq!(srgb_encode(0.18), 118);
        // The linear segment ends at 0.0031308 (12.92 × it = 0.04045 → 10.3), and the
        // curve continues from there without a jump.
        assert_eq!(srgb_encode(0.003_130_8), 10);
        assert_eq!(srgb_encode(0.003_131), 10);
        assert_eq!(srgb_encode(0.001), 3); // 12.92 × 0.001 × 255 = 3.29
        assert_eq!(srgb_encode(-1.0), 0);
        assert_eq!(srgb_encode(7.0), 255);
        assert_eq!(srgb_encode(f32::NAN), 0);
        assert_eq!(srgb_encode(f32::INFINITY), 255);
    }

    fn sample_image() -> HdrImage {
        let (width, height) = (3, 2);
        let pixels = (0..width * height)
            .map(|i| Vec3::new(i as f32 * 0.25, -(i as f32), 1e6 + i as f32 * 0.5))
            .collect();
        HdrImage { width, height, pixels }
    }

    #[test]
    fn pfm_round_trips_and_stores_the_bottom_row_first() {
        let image = sample_image();
        let path = std::env::temp_dir().join(format!("lightwave-truth-{}.pfm", std::process::id()));
        image.write_pfm(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let header = b"PF\n3 2\n-1.0\n";
        assert_eq!(&bytes[..header.len()], header);
        // The first pixel in the file is the bottom row's first: pixel (0, 1) = index 3.
        let first = f32::from_le_bytes(bytes[header.len()..header.len() + 4].try_into().unwrap());
        assert_eq!(first, image.pixel(0, 1).x);
        let back = HdrImage::read_pfm(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(back, image);
    }

    #[test]
    fn pfm_reader_rejects_truncated_data_and_grey_maps() {
        let dir = std::env::temp_dir();
        let path = dir.join(format!("lightwave-truth-bad-{}.pfm", std::process::id()));
        std::fs::write(&path, b"PF\n2 2\n-1.0\n\0\0\0\0").unwrap();
        assert!(HdrImage::read_pfm(&path).is_err());
        std::fs::write(&path, b"Pf\n1 1\n-1.0\n\0\0\0\0").unwrap();
        assert!(HdrImage::read_pfm(&path).is_err());
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn srgb8_image_encodes_every_channel() {
        let image =
            HdrImage { width: 2, height: 1, pixels: vec![Vec3::new(0.0, 0.5, 1.0), Vec3::splat(2.0)] };
        let png = image.to_srgb8();
        assert_eq!(png.get_pixel(0, 0).0, [0, 188, 255, 255]);
        assert_eq!(png.get_pixel(1, 0).0, [255, 255, 255, 255]);
    }
}
