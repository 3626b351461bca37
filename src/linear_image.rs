//! Linear float images: OpenEXR and PFM read/write (lossless 32-bit float, chosen by the file's extension;
//! both readable by Mitsuba, numpy and HDR tools), a tonemapped PNG for viewing, and the hair coverage mask
//! as an 8-bit grey PNG.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use glam::Vec3;
use thiserror::Error;

/// A linear-RGB image, row-major from the top-left pixel; radiance in W/(m²·sr).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width × height` pixels, top row first.
    pub pixels: Vec<Vec3>,
}

/// Why an image could not be read or written, naming the file.
#[derive(Debug, Error)]
pub enum ImageError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not a readable colour PFM or EXR, its header or size is wrong, or its extension is neither.
    #[error("{path}: {what}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        what: String,
    },
    /// PNG encoding failed.
    #[error("{path}: {source}")]
    Png {
        /// The file.
        path: PathBuf,
        /// The encoder's error.
        source: png::EncodingError,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ImageError + '_ {
    move |source| ImageError::Io {
        path: path.into(),
        source,
    }
}

/// Tonemap for viewing: x/(1 + x) per channel (keeps highlights), then the sRGB transfer curve, 8 bits.
pub fn tonemap(x: Vec3) -> [u8; 3] {
    let f = |v: f32| {
        let v = (v.max(0.0) / (1.0 + v.max(0.0))).min(1.0);
        let s = if v <= 0.003_130_8 {
            12.92 * v
        } else {
            1.055 * v.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0 + 0.5) as u8
    };
    [f(x.x), f(x.y), f(x.z)]
}

fn write_png8(path: &Path, width: u32, height: u32, color: png::ColorType, data: &[u8]) -> Result<(), ImageError> {
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(&mut bytes, width, height);
    enc.set_color(color);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()
        .and_then(|mut w| w.write_image_data(data))
        .map_err(|source| ImageError::Png {
            path: path.into(),
            source,
        })?;
    crate::presets::write_atomically(path, &bytes).map_err(io(path))
}

/// Writes a coverage mask (fractions in [0, 1], row-major) as an 8-bit grey PNG.
pub fn write_mask_png(path: &Path, width: u32, height: u32, coverage: &[f32]) -> Result<(), ImageError> {
    let data: Vec<u8> = coverage
        .iter()
        .map(|c| (c.clamp(0.0, 1.0) * 255.0 + 0.5) as u8)
        .collect();
    write_png8(path, width, height, png::ColorType::Grayscale, &data)
}

/// Writes 8-bit RGB pixels (row-major, 3 bytes each) as a PNG.
pub fn write_rgb8_png(path: &Path, width: u32, height: u32, data: &[u8]) -> Result<(), ImageError> {
    write_png8(path, width, height, png::ColorType::Rgb, data)
}

/// RGB8 panels of one height side by side, each pixel repeated `scale` × `scale` times: (width, height, data).
pub fn side_by_side(panels: &[(u32, &[u8])], height: u32, scale: u32) -> (u32, u32, Vec<u8>) {
    let scale = scale.max(1) as usize;
    let width: u32 = panels.iter().map(|p| p.0).sum::<u32>() * scale as u32;
    let mut data = Vec::with_capacity(width as usize * height as usize * scale * 3);
    for y in 0..height as usize * scale {
        for (w, pixels) in panels {
            let row = &pixels[(y / scale) * *w as usize * 3..][..*w as usize * 3];
            for px in row.chunks_exact(3) {
                for _ in 0..scale {
                    data.extend_from_slice(px);
                }
            }
        }
    }
    (width, height * scale as u32, data)
}

/// Reads a mask written by [`write_mask_png`] back as fractions in [0, 1].
pub fn read_mask_png(path: &Path) -> Result<(u32, u32, Vec<f32>), ImageError> {
    let file = std::fs::File::open(path).map_err(io(path))?;
    let bad = |what: String| ImageError::Format {
        path: path.into(),
        what,
    };
    let mut reader = png::Decoder::new(BufReader::new(file))
        .read_info()
        .map_err(|e| bad(e.to_string()))?;
    let mut buf = vec![0; reader.output_buffer_size().unwrap_or(0)];
    let info = reader.next_frame(&mut buf).map_err(|e| bad(e.to_string()))?;
    if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Eight {
        return Err(bad("mask must be 8-bit grey".into()));
    }
    Ok((
        info.width,
        info.height,
        buf[..info.buffer_size()].iter().map(|&b| b as f32 / 255.0).collect(),
    ))
}

/// The linear float formats, told apart by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LinearFormat {
    Exr,
    Pfm,
}

/// Whether `path` names a linear image format (`.exr` or `.pfm`); checked before long renders.
pub fn check_linear_path(path: &Path) -> Result<(), ImageError> {
    LinearFormat::of(path).map(|_| ())
}

impl LinearFormat {
    fn of(path: &Path) -> Result<Self, ImageError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("exr") => Ok(Self::Exr),
            Some("pfm") => Ok(Self::Pfm),
            _ => Err(ImageError::Format {
                path: path.into(),
                what: "linear images are .exr or .pfm".into(),
            }),
        }
    }
}

impl Image {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![Vec3::ZERO; (width * height) as usize],
        }
    }

    /// Writes the linear image as `.exr` (RGB 32-bit float) or `.pfm`, by the path's extension, through a
    /// temporary file and a rename so that a reader never sees half an image.
    pub fn write(&self, path: &Path) -> Result<(), ImageError> {
        let bytes = match LinearFormat::of(path)? {
            LinearFormat::Exr => self.exr_bytes(path)?,
            LinearFormat::Pfm => self.pfm_bytes(),
        };
        crate::presets::write_atomically(path, &bytes).map_err(io(path))
    }

    /// Reads a linear `.exr` or `.pfm` image, by the path's extension.
    pub fn read(path: &Path) -> Result<Self, ImageError> {
        match LinearFormat::of(path)? {
            LinearFormat::Exr => Self::read_exr(path),
            LinearFormat::Pfm => Self::read_pfm(path),
        }
    }

    fn exr_bytes(&self, path: &Path) -> Result<Vec<u8>, ImageError> {
        use image::ImageEncoder;
        let data: Vec<u8> = self
            .pixels
            .iter()
            .flat_map(|p| p.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let mut out = std::io::Cursor::new(Vec::new());
        image::codecs::openexr::OpenExrEncoder::new(&mut out)
            .write_image(&data, self.width, self.height, image::ExtendedColorType::Rgb32F)
            .map_err(|e| ImageError::Format {
                path: path.into(),
                what: format!("EXR encoding failed: {e}"),
            })?;
        Ok(out.into_inner())
    }

    fn read_exr(path: &Path) -> Result<Self, ImageError> {
        let file = BufReader::new(std::fs::File::open(path).map_err(io(path))?);
        let decoded = image::ImageReader::with_format(file, image::ImageFormat::OpenExr)
            .decode()
            .map_err(|e| ImageError::Format {
                path: path.into(),
                what: format!("not a readable EXR: {e}"),
            })?
            .into_rgb32f();
        let (width, height) = decoded.dimensions();
        let pixels = decoded.pixels().map(|p| Vec3::from_array(p.0)).collect();
        Ok(Self { width, height, pixels })
    }

    /// Little-endian colour PFM (`PF`, scale −1, rows bottom to top as the format wants).
    fn pfm_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(32 + 12 * self.pixels.len());
        out.extend_from_slice(format!("PF\n{} {}\n-1.0\n", self.width, self.height).as_bytes());
        for row in self.pixels.chunks(self.width as usize).rev() {
            for p in row {
                for c in p.to_array() {
                    out.extend_from_slice(&c.to_le_bytes());
                }
            }
        }
        out
    }

    /// Reads a colour PFM of either byte order.
    fn read_pfm(path: &Path) -> Result<Self, ImageError> {
        let bad = |what: &str| ImageError::Format {
            path: path.into(),
            what: format!("not a colour PFM: {what}"),
        };
        let mut r = BufReader::new(std::fs::File::open(path).map_err(io(path))?);
        let mut header = Vec::new();
        while header.iter().filter(|&&b| b == b'\n').count() < 3 {
            let n = r.read_until(b'\n', &mut header).map_err(io(path))?;
            if n == 0 {
                return Err(bad("truncated header"));
            }
        }
        let text = String::from_utf8_lossy(&header);
        let mut words = text.split_whitespace();
        if words.next() != Some("PF") {
            return Err(bad("magic is not PF"));
        }
        let mut num = || {
            words
                .next()
                .and_then(|w| w.parse::<f64>().ok())
                .ok_or_else(|| bad("bad size or scale"))
        };
        let (width, height, scale) = (num()? as u32, num()? as u32, num()?);
        let mut data = Vec::new();
        r.read_to_end(&mut data).map_err(io(path))?;
        let n = (width as usize) * (height as usize);
        if data.len() < 12 * n || n == 0 {
            return Err(bad("pixel data shorter than width × height × 3 floats"));
        }
        let float = |i: usize| {
            let b = [data[4 * i], data[4 * i + 1], data[4 * i + 2], data[4 * i + 3]];
            if scale < 0.0 {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            }
        };
        let mut pixels = Vec::with_capacity(n);
        for y in (0..height as usize).rev() {
            for x in 0..width as usize {
                let i = 3 * (y * width as usize + x);
                pixels.push(Vec3::new(float(i), float(i + 1), float(i + 2)));
            }
        }
        Ok(Self { width, height, pixels })
    }

    /// The tonemapped ([`tonemap`]) image, 8-bit RGB, row-major.
    pub fn tonemapped(&self) -> Vec<u8> {
        self.pixels.iter().flat_map(|p| tonemap(*p)).collect()
    }

    /// Writes the tonemapped ([`tonemap`]) image as an 8-bit RGB PNG.
    pub fn write_png(&self, path: &Path) -> Result<(), ImageError> {
        write_rgb8_png(path, self.width, self.height, &self.tonemapped())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn side_by_side_repeats_pixels_and_keeps_panel_order() {
        let (a, b) = ([1u8, 2, 3], [7u8, 8, 9, 4, 5, 6]);
        let (w, h, data) = side_by_side(&[(1, &a), (2, &b)], 1, 2);
        assert_eq!((w, h, data.len()), (6, 2, 36));
        let row = [1, 2, 3, 1, 2, 3, 7, 8, 9, 7, 8, 9, 4, 5, 6, 4, 5, 6];
        assert_eq!(data[..18], row);
        assert_eq!(data[18..], row);
    }

    #[test]
    fn pfm_and_mask_round_trip() {
        let dir = std::env::temp_dir().join(format!("hair-lookdev-image-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut img = Image::new(3, 2);
        img.pixels[1] = Vec3::new(1.0, 2.0, 3.5);
        img.pixels[5] = Vec3::new(0.25, 0.0, 1e-3);
        for name in ["a.pfm", "a.exr"] {
            img.write(&dir.join(name)).unwrap();
            assert_eq!(Image::read(&dir.join(name)).unwrap(), img, "{name}");
        }
        assert!(matches!(img.write(&dir.join("a.tiff")), Err(ImageError::Format { .. })));
        std::fs::write(dir.join("bad.exr"), b"not an exr").unwrap();
        assert!(matches!(
            Image::read(&dir.join("bad.exr")),
            Err(ImageError::Format { .. })
        ));
        img.write_png(&dir.join("a.png")).unwrap();
        write_mask_png(&dir.join("m.png"), 3, 2, &[0.0, 1.0, 0.5, 0.2, 0.0, 1.0]).unwrap();
        let (w, h, m) = read_mask_png(&dir.join("m.png")).unwrap();
        assert_eq!((w, h, m.len()), (3, 2, 6));
        assert!((m[2] - 0.5).abs() < 0.01 && m[1] == 1.0);
        assert!(matches!(
            Image::read(&dir.join("m.png")),
            Err(ImageError::Format { .. })
        ));
        assert_eq!(tonemap(Vec3::ZERO), [0, 0, 0]);
    }
}
