//! Pixels to image files, the one place the project encodes a screenshot: PNG (lossless, fast
//! filter) for records and people, JPEG (4:2:0, optimized Huffman tables) for models, and the
//! resize both may need first. The bridge serves frames with these, the reflectors encode
//! their annotated frames with them, and the model client re-encodes an image a caller gave
//! in another form with them.

use image::{ImageBuffer, Rgba};

/// Why an image could not be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    #[error("{len} bytes are not a {width}x{height} RGBA image")]
    WrongSize { len: usize, width: u32, height: u32 },
    #[error("a JPEG is at most 65535 pixels a side; this image is {width}x{height}")]
    TooLargeForJpeg { width: u32, height: u32 },
    #[error("JPEG quality {0} is not in 1..=100")]
    Quality(u8),
    #[error("cannot encode the image: {0}")]
    Encoder(String),
    #[error("cannot decode the image: {0}")]
    Decoder(String),
}

/// Decoded pixels: width, height and RGBA bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Decoded {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

/// A PNG or JPEG file back to RGBA pixels. JPEGs go through jpeg-decoder: the image crate's
/// own decoder (zune-jpeg 0.5) gets the colours of a 4:2:0 JPEG with optimized Huffman
/// tables, the kind [`jpeg`] writes, wrong, though libjpeg-turbo, Pillow and browsers read
/// the same file right.
pub fn decode(bytes: &[u8]) -> Result<Decoded, EncodeError> {
    let failed = |e: &dyn std::fmt::Display| EncodeError::Decoder(e.to_string());
    if !bytes.starts_with(&[0xff, 0xd8]) {
        let image = image::load_from_memory(bytes)
            .map_err(|e| failed(&e))?
            .into_rgba8();
        return Ok(Decoded {
            width: image.width(),
            height: image.height(),
            rgba: image.into_raw(),
        });
    }
    let mut decoder = jpeg_decoder::Decoder::new(bytes);
    let pixels = decoder.decode().map_err(|e| failed(&e))?;
    let info = decoder
        .info()
        .ok_or_else(|| failed(&"a JPEG without a header"))?;
    let rgba = match info.pixel_format {
        jpeg_decoder::PixelFormat::RGB24 => pixels
            .chunks_exact(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect(),
        jpeg_decoder::PixelFormat::L8 => pixels.iter().flat_map(|&v| [v, v, v, 255]).collect(),
        other => return Err(failed(&format!("{other:?} JPEGs are not read"))),
    };
    Ok(Decoded {
        width: u32::from(info.width),
        height: u32::from(info.height),
        rgba,
    })
}

fn check(rgba: &[u8], width: u32, height: u32) -> Result<(), EncodeError> {
    let want = u64::from(width) * u64::from(height) * 4;
    if width == 0 || height == 0 || rgba.len() as u64 != want {
        return Err(EncodeError::WrongSize {
            len: rgba.len(),
            width,
            height,
        });
    }
    Ok(())
}

/// A PNG of RGBA pixels (fast compression, the `Sub` filter: about a third of the raw size
/// on a phone screen, in a few tens of milliseconds for 1080x2400).
pub fn png(rgba: &[u8], width: u32, height: u32) -> Result<Vec<u8>, EncodeError> {
    check(rgba, width, height)?;
    let mut out = Vec::new();
    let encoder = image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Sub,
    );
    image::ImageEncoder::write_image(
        encoder,
        rgba,
        width,
        height,
        image::ExtendedColorType::Rgba8,
    )
    .map_err(|e| EncodeError::Encoder(e.to_string()))?;
    Ok(out)
}

/// A JPEG of RGBA pixels (alpha dropped) at `quality` (1..=100): chroma subsampled 4:2:0 and
/// Huffman tables optimized for the image, so a 1080x2400 phone screen at 80 is about 90 KB
/// with its text still sharp.
pub fn jpeg(rgba: &[u8], width: u32, height: u32, quality: u8) -> Result<Vec<u8>, EncodeError> {
    check(rgba, width, height)?;
    if !(1..=100).contains(&quality) {
        return Err(EncodeError::Quality(quality));
    }
    let (Ok(w), Ok(h)) = (u16::try_from(width), u16::try_from(height)) else {
        return Err(EncodeError::TooLargeForJpeg { width, height });
    };
    let mut out = Vec::new();
    let mut encoder = jpeg_encoder::Encoder::new(&mut out, quality);
    encoder.set_sampling_factor(jpeg_encoder::SamplingFactor::R_4_2_0);
    encoder.set_optimized_huffman_tables(true);
    encoder
        .encode(rgba, w, h, jpeg_encoder::ColorType::Rgba)
        .map_err(|e| EncodeError::Encoder(e.to_string()))?;
    Ok(out)
}

/// RGBA pixels resized to `to_width x to_height`: area averaging when both sides shrink (what
/// a model server's own downscale of a screenshot sees), Catmull-Rom (bicubic) otherwise.
/// The same size gives the pixels back unchanged.
pub fn resize(
    rgba: &[u8],
    width: u32,
    height: u32,
    to_width: u32,
    to_height: u32,
) -> Result<Vec<u8>, EncodeError> {
    check(rgba, width, height)?;
    if to_width == 0 || to_height == 0 {
        return Err(EncodeError::WrongSize {
            len: 0,
            width: to_width,
            height: to_height,
        });
    }
    if (to_width, to_height) == (width, height) {
        return Ok(rgba.to_vec());
    }
    let image: ImageBuffer<Rgba<u8>, &[u8]> =
        ImageBuffer::from_raw(width, height, rgba).ok_or(EncodeError::WrongSize {
            len: rgba.len(),
            width,
            height,
        })?;
    let resized = if to_width <= width && to_height <= height {
        image::imageops::thumbnail(&image, to_width, to_height)
    } else {
        image::imageops::resize(
            &image,
            to_width,
            to_height,
            image::imageops::FilterType::CatmullRom,
        )
    };
    Ok(resized.into_raw())
}

/// The size that keeps the aspect ratio with the longer side at most `max_side` (never
/// larger than `width x height`; each side at least 1).
pub fn fit(width: u32, height: u32, max_side: u32) -> (u32, u32) {
    let longest = width.max(height);
    if max_side == 0 || max_side >= longest {
        return (width, height);
    }
    let scale = |side: u32| {
        u32::try_from(u64::from(side) * u64::from(max_side) / u64::from(longest))
            .unwrap_or(u32::MAX)
            .max(1)
    };
    (scale(width), scale(height))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn screen(width: u32, height: u32) -> Vec<u8> {
        let mut rgba = Vec::with_capacity((width * height * 4) as usize);
        for y in 0..height {
            for x in 0..width {
                let band = if (y / 20) % 2 == 0 { 240 } else { 30 };
                rgba.extend_from_slice(&[band, (x % 256) as u8, 90, 255]);
            }
        }
        rgba
    }

    #[test]
    fn a_png_decodes_to_the_same_pixels() {
        let rgba = screen(64, 100);
        let png = png(&rgba, 64, 100).unwrap();
        let back = decode(&png).unwrap();
        assert_eq!((back.width, back.height), (64, 100));
        assert_eq!(back.rgba, rgba);
        assert!(matches!(
            decode(&[0xff, 0xd8, 1]),
            Err(EncodeError::Decoder(_))
        ));
        assert!(matches!(decode(b"nope"), Err(EncodeError::Decoder(_))));
    }

    #[test]
    fn a_jpeg_is_close_to_the_pixels_and_smaller_at_lower_quality() {
        let rgba = screen(160, 240);
        let good = jpeg(&rgba, 160, 240, 95).unwrap();
        let small = jpeg(&rgba, 160, 240, 30).unwrap();
        assert!(
            small.len() < good.len(),
            "{} >= {}",
            small.len(),
            good.len()
        );
        let back = decode(&good).unwrap();
        assert_eq!((back.width, back.height), (160, 240));
        let off: u64 = back
            .rgba
            .iter()
            .zip(&rgba)
            .map(|(a, b)| u64::from(a.abs_diff(*b)))
            .sum();
        let mean = off as f64 / rgba.len() as f64;
        assert!(mean < 6.0, "mean difference {mean}");
    }

    #[test]
    fn bad_input_is_refused_with_what_is_wrong() {
        assert_eq!(
            png(&[0; 10], 2, 2),
            Err(EncodeError::WrongSize {
                len: 10,
                width: 2,
                height: 2
            })
        );
        assert_eq!(jpeg(&[0; 16], 2, 2, 0), Err(EncodeError::Quality(0)));
        let err = jpeg(&vec![0; 70_000 * 4], 70_000, 1, 80).unwrap_err();
        assert!(err.to_string().contains("65535"), "{err}");
    }

    #[test]
    fn resizing_keeps_the_same_size_and_makes_the_asked_one() {
        let rgba = screen(100, 200);
        assert_eq!(resize(&rgba, 100, 200, 100, 200).unwrap(), rgba);
        assert_eq!(
            resize(&rgba, 100, 200, 50, 100).unwrap().len(),
            50 * 100 * 4
        );
        assert_eq!(
            resize(&rgba, 100, 200, 112, 224).unwrap().len(),
            112 * 224 * 4
        );
        assert!(resize(&rgba, 100, 200, 0, 10).is_err());
    }

    #[test]
    fn fit_keeps_the_ratio_and_never_grows() {
        assert_eq!(fit(1080, 2400, 1280), (576, 1280));
        assert_eq!(fit(1080, 2400, 4000), (1080, 2400));
        assert_eq!(fit(2400, 1080, 1200), (1200, 540));
        assert_eq!(fit(1, 5000, 10), (1, 10));
    }
}
