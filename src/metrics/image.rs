//! An 8-bit RGB frame buffer and its PNG input/output.

use std::path::{Path, PathBuf};

use image::ImageEncoder;

/// Errors from reading, decoding or encoding PNG images.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// The file could not be read.
    #[error("cannot read image {}", path.display())]
    Read {
        /// The file that failed.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// The file was read but is not a decodable PNG.
    #[error("{} is not a valid PNG image: {message}", path.display())]
    Decode {
        /// The file that failed.
        path: PathBuf,
        /// The decoder's complaint (flattened: the decoder repeats itself along its chain).
        message: String,
    },
    /// The image's fields are inconsistent, so it cannot be encoded.
    #[error("image is malformed: {0}")]
    Malformed(String),
    /// The PNG encoder rejected the image.
    #[error("cannot encode PNG")]
    Encode(#[source] image::ImageError),
    /// The encoded PNG could not be written.
    #[error("cannot write image {}", path.display())]
    Write {
        /// The file that failed.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
}

/// An 8-bit RGB image, row-major with the top row first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` pixels, row-major, top row first.
    pub pixels: Vec<[u8; 3]>,
}

impl Image {
    /// A `width` × `height` image filled with `fill`.
    pub fn new(width: u32, height: u32, fill: [u8; 3]) -> Image {
        Image {
            width,
            height,
            pixels: vec![fill; width as usize * height as usize],
        }
    }

    fn index(&self, x: u32, y: u32) -> usize {
        assert!(
            x < self.width && y < self.height,
            "pixel ({x}, {y}) outside {}x{} image",
            self.width,
            self.height
        );
        y as usize * self.width as usize + x as usize
    }

    /// The pixel at column `x`, row `y` (0 = top). Panics if out of bounds (a caller bug).
    pub fn get(&self, x: u32, y: u32) -> [u8; 3] {
        self.pixels[self.index(x, y)]
    }

    /// Sets the pixel at column `x`, row `y` (0 = top). Panics if out of bounds (a caller bug).
    pub fn set(&mut self, x: u32, y: u32, c: [u8; 3]) {
        let i = self.index(x, y);
        self.pixels[i] = c;
    }

    /// Checks that the fields describe an encodable image.
    pub fn validate(&self) -> Result<(), ImageError> {
        if self.width == 0 || self.height == 0 {
            return Err(ImageError::Malformed(format!(
                "{}x{} has a zero dimension",
                self.width, self.height
            )));
        }
        let want = self.width as u64 * self.height as u64;
        if self.pixels.len() as u64 != want {
            return Err(ImageError::Malformed(format!(
                "{}x{} needs {want} pixels but has {}",
                self.width,
                self.height,
                self.pixels.len()
            )));
        }
        Ok(())
    }

    /// Encodes as an 8-bit RGB PNG, reporting a malformed image as an error.
    pub fn try_encode_png(&self) -> Result<Vec<u8>, ImageError> {
        self.validate()?;
        let raw: Vec<u8> = self.pixels.iter().flatten().copied().collect();
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(
                &raw,
                self.width,
                self.height,
                image::ExtendedColorType::Rgb8,
            )
            .map_err(ImageError::Encode)?;
        Ok(out)
    }

    /// Encodes as an 8-bit RGB PNG.
    ///
    /// Panics only if the image is malformed (a zero dimension, or `pixels.len()` not
    /// `width * height`), which no constructor in this crate produces; use
    /// [`Image::try_encode_png`] for images built by hand.
    pub fn encode_png(&self) -> Vec<u8> {
        match self.try_encode_png() {
            Ok(bytes) => bytes,
            Err(e) => panic!("encode_png on an invalid image: {e}"),
        }
    }

    /// Writes the image as a PNG, atomically (a crash never leaves half a file).
    pub fn save_png(&self, path: &Path) -> Result<(), ImageError> {
        let bytes = self.try_encode_png()?;
        crate::util::write_atomic(path, &bytes).map_err(|source| ImageError::Write {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Decodes PNG bytes of any colour type and bit depth to RGB8; `path` names them in errors.
    ///
    /// Grey is replicated to three channels, 16-bit samples are scaled to 8 bits and alpha is
    /// dropped (not composited), so a transparent pixel keeps its stored colour.
    pub fn decode_png(bytes: &[u8], path: &Path) -> Result<Image, ImageError> {
        let decoded =
            image::load_from_memory_with_format(bytes, image::ImageFormat::Png).map_err(|e| {
                ImageError::Decode {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                }
            })?;
        let rgb = decoded.to_rgb8();
        let (width, height) = rgb.dimensions();
        let pixels = rgb.pixels().map(|p| p.0).collect();
        Ok(Image {
            width,
            height,
            pixels,
        })
    }

    /// Reads a PNG file of any colour type and bit depth as RGB8 (see [`Image::decode_png`]).
    pub fn load_png(path: &Path) -> Result<Image, ImageError> {
        let bytes = std::fs::read(path).map_err(|source| ImageError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Image::decode_png(&bytes, path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn get_set_row_major() {
        let mut im = Image::new(3, 2, [0, 0, 0]);
        im.set(2, 1, [1, 2, 3]);
        assert_eq!(im.get(2, 1), [1, 2, 3]);
        assert_eq!(im.pixels[5], [1, 2, 3]);
        assert_eq!(im.get(0, 0), [0, 0, 0]);
    }

    #[test]
    fn malformed_images_are_errors_not_panics() {
        assert!(Image::new(0, 4, [0; 3]).try_encode_png().is_err());
        let mut im = Image::new(2, 2, [0; 3]);
        im.pixels.pop();
        assert!(im.try_encode_png().is_err());
    }

    #[test]
    fn grey_and_alpha_pngs_decode_to_rgb() {
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(&[10, 255, 20, 0], 2, 1, image::ExtendedColorType::La8)
            .expect("encode test PNG");
        let im = Image::decode_png(&out, Path::new("t.png")).expect("decode");
        assert_eq!(im.pixels, vec![[10, 10, 10], [20, 20, 20]]);
    }
}
