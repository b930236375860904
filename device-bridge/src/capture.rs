//! Screenshots: parsing raw `screencap` output, comparing frames for the settle wait,
//! encoding (PNG, JPEG, raw RGBA, optional downscale) and the bounded per-device frame cache.
//!
//! Raw `screencap` (over `exec:`) sends a small header (width, height, pixel format and,
//! from Android 9, a colour space: 16 bytes; 12 bytes before) followed by the pixels, so the
//! device does no compression; the host encodes, off the async workers.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex, PoisonError};

use image::{ImageBuffer, Rgba};
use mobileuse_protocol::{FrameId, FrameMeta, ImageFormat};
use tokio::sync::OnceCell;

/// How a device's screen is captured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CaptureMethod {
    /// `exec:screencap`: raw pixels, encoded on the host (fast).
    Raw,
    /// `exec:screencap -p`: PNG encoded on the device (slow on real phones; the fallback).
    Png,
}

impl CaptureMethod {
    pub fn as_str(self) -> &'static str {
        match self {
            CaptureMethod::Raw => "screencap-raw",
            CaptureMethod::Png => "screencap-png",
        }
    }
}

/// Pixels of one screenshot: RGBA, 8 bits a channel, row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pixels {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

/// Why a capture could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CaptureError {
    #[error("raw screencap output of {len} bytes does not fit a {width}x{height} header")]
    BadRawSize { len: usize, width: u32, height: u32 },
    #[error("raw screencap uses pixel format {0}, which the bridge does not read")]
    UnsupportedFormat(u32),
    #[error("screencap output is too short ({0} bytes); is the screen on?")]
    TooShort(usize),
    #[error("cannot decode the PNG from screencap -p: {0}")]
    Png(String),
    #[error("cannot encode the frame: {0}")]
    Encode(String),
    #[error("{0:?} frames are not supported by this bridge; ask for png, jpeg or rgba8")]
    FormatUnavailable(ImageFormat),
}

fn le32(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

/// Parses raw `screencap` output into RGBA pixels.
pub fn parse_raw(mut bytes: Vec<u8>) -> Result<Pixels, CaptureError> {
    if bytes.len() < 12 {
        return Err(CaptureError::TooShort(bytes.len()));
    }
    let width = le32(&bytes, 0);
    let height = le32(&bytes, 4);
    let format = le32(&bytes, 8);
    let area = width as usize * height as usize;
    let bpp = match format {
        1 | 2 | 5 => 4,
        3 => 3,
        4 => 2,
        other => return Err(CaptureError::UnsupportedFormat(other)),
    };
    let body = area * bpp;
    let header = match bytes.len().checked_sub(body) {
        Some(16) => 16,
        Some(12) => 12,
        _ => {
            return Err(CaptureError::BadRawSize {
                len: bytes.len(),
                width,
                height,
            })
        }
    };
    let rgba = match format {
        1 => {
            bytes.drain(..header);
            bytes
        }
        2 => {
            bytes.drain(..header);
            for px in bytes.chunks_exact_mut(4) {
                px[3] = 255;
            }
            bytes
        }
        5 => {
            bytes.drain(..header);
            for px in bytes.chunks_exact_mut(4) {
                px.swap(0, 2);
            }
            bytes
        }
        3 => bytes[header..]
            .chunks_exact(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect(),
        _ => bytes[header..]
            .chunks_exact(2)
            .flat_map(|p| {
                let v = u16::from_le_bytes([p[0], p[1]]);
                let r = ((v >> 11) & 0x1f) as u8;
                let g = ((v >> 5) & 0x3f) as u8;
                let b = (v & 0x1f) as u8;
                [r << 3 | r >> 2, g << 2 | g >> 4, b << 3 | b >> 2, 255]
            })
            .collect(),
    };
    Ok(Pixels {
        width,
        height,
        rgba,
    })
}

/// Decodes `screencap -p` output.
pub fn parse_png(bytes: &[u8]) -> Result<Pixels, CaptureError> {
    let image = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .map_err(|e| CaptureError::Png(e.to_string()))?
        .into_rgba8();
    Ok(Pixels {
        width: image.width(),
        height: image.height(),
        rgba: image.into_raw(),
    })
}

/// Encodes `pixels` as asked. CPU-heavy: call from `spawn_blocking`.
pub fn encode(
    pixels: &Pixels,
    format: ImageFormat,
    max_side: Option<u32>,
) -> Result<(Vec<u8>, u32, u32), CaptureError> {
    let image: ImageBuffer<Rgba<u8>, &[u8]> =
        ImageBuffer::from_raw(pixels.width, pixels.height, pixels.rgba.as_slice()).ok_or_else(
            || {
                CaptureError::Encode(format!(
                    "{} bytes are not a {}x{} RGBA image",
                    pixels.rgba.len(),
                    pixels.width,
                    pixels.height
                ))
            },
        )?;
    let longest = pixels.width.max(pixels.height);
    let scaled = match max_side {
        Some(max) if max > 0 && max < longest => {
            let w = ((u64::from(pixels.width) * u64::from(max)) / u64::from(longest)).max(1) as u32;
            let h =
                ((u64::from(pixels.height) * u64::from(max)) / u64::from(longest)).max(1) as u32;
            // Area averaging: fast, and what a model's own resize would see.
            Some(image::imageops::thumbnail(&image, w, h))
        }
        _ => None,
    };
    let (raw, width, height): (&[u8], u32, u32) = match &scaled {
        Some(img) => (img.as_raw(), img.width(), img.height()),
        None => (pixels.rgba.as_slice(), pixels.width, pixels.height),
    };
    let mut out = Vec::new();
    match format {
        ImageFormat::Rgba8 => out.extend_from_slice(raw),
        ImageFormat::Png => {
            let encoder = image::codecs::png::PngEncoder::new_with_quality(
                &mut out,
                image::codecs::png::CompressionType::Fast,
                image::codecs::png::FilterType::Sub,
            );
            image::ImageEncoder::write_image(
                encoder,
                raw,
                width,
                height,
                image::ExtendedColorType::Rgba8,
            )
            .map_err(|e| CaptureError::Encode(e.to_string()))?;
        }
        ImageFormat::Jpeg => {
            // Through the image crate (optimised even in debug builds of this crate).
            let rgba = image::RgbaImage::from_raw(width, height, raw.to_vec())
                .ok_or_else(|| CaptureError::Encode("scaled image has the wrong size".into()))?;
            let rgb = image::DynamicImage::ImageRgba8(rgba).into_rgb8().into_raw();
            let encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 85);
            image::ImageEncoder::write_image(
                encoder,
                &rgb,
                width,
                height,
                image::ExtendedColorType::Rgb8,
            )
            .map_err(|e| CaptureError::Encode(e.to_string()))?;
        }
        ImageFormat::Webp => return Err(CaptureError::FormatUnavailable(format)),
    }
    Ok((out, width, height))
}

/// One cached frame: its metadata, the pixels while they are fresh, and the lossless PNG
/// (made in the background right after capture; the pixels are then dropped).
#[derive(Debug)]
pub struct CachedFrame {
    pub meta: FrameMeta,
    pixels: Mutex<Option<Arc<Pixels>>>,
    png: OnceCell<Arc<Vec<u8>>>,
    /// Set when newer frames push this one out of the raw window: drop the pixels once
    /// the PNG exists.
    stale: std::sync::atomic::AtomicBool,
}

impl CachedFrame {
    pub fn new(meta: FrameMeta, pixels: Arc<Pixels>) -> Arc<CachedFrame> {
        Arc::new(CachedFrame {
            meta,
            pixels: Mutex::new(Some(pixels)),
            png: OnceCell::new(),
            stale: std::sync::atomic::AtomicBool::new(false),
        })
    }

    fn fresh_pixels(&self) -> Option<Arc<Pixels>> {
        self.pixels
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// The lossless PNG, encoded once (on a blocking thread).
    pub async fn png(&self) -> Result<Arc<Vec<u8>>, CaptureError> {
        self.png
            .get_or_try_init(|| async {
                let pixels = self.fresh_pixels().ok_or_else(|| {
                    CaptureError::Encode("frame pixels were dropped before encoding".into())
                })?;
                let encoded =
                    tokio::task::spawn_blocking(move || encode(&pixels, ImageFormat::Png, None))
                        .await
                        .map_err(|e| CaptureError::Encode(e.to_string()))??;
                Ok(Arc::new(encoded.0))
            })
            .await
            .cloned()
    }

    /// Encodes the PNG; drops the pixels if the frame is already stale.
    pub async fn compact(&self) -> Result<(), CaptureError> {
        self.png().await?;
        if self.stale.load(std::sync::atomic::Ordering::SeqCst) {
            self.release_pixels();
        }
        Ok(())
    }

    /// Marks the frame as old: its pixels go as soon as its PNG exists (the cache then
    /// holds it compressed only).
    pub fn mark_stale(&self) {
        self.stale.store(true, std::sync::atomic::Ordering::SeqCst);
        if self.png.initialized() {
            self.release_pixels();
        }
    }

    fn release_pixels(&self) {
        *self.pixels.lock().unwrap_or_else(PoisonError::into_inner) = None;
    }

    /// Whether the raw pixels are still held.
    pub fn holds_pixels(&self) -> bool {
        self.fresh_pixels().is_some()
    }

    /// The frame in `format`, downscaled to `max_side` if asked: `(bytes, width, height)`.
    pub async fn render(
        &self,
        format: ImageFormat,
        max_side: Option<u32>,
    ) -> Result<(Vec<u8>, u32, u32), CaptureError> {
        let unscaled = max_side.is_none_or(|m| m >= self.meta.width.max(self.meta.height));
        if format == ImageFormat::Png && unscaled {
            let png = self.png().await?;
            return Ok((png.as_ref().clone(), self.meta.width, self.meta.height));
        }
        let pixels = match self.fresh_pixels() {
            Some(p) => p,
            None => {
                let png = self.png().await?;
                Arc::new(
                    tokio::task::spawn_blocking(move || parse_png(&png))
                        .await
                        .map_err(|e| CaptureError::Encode(e.to_string()))??,
                )
            }
        };
        tokio::task::spawn_blocking(move || encode(&pixels, format, max_side))
            .await
            .map_err(|e| CaptureError::Encode(e.to_string()))?
    }
}

/// Frames whose raw pixels stay in memory (the ones callers fetch right after an action),
/// so re-encoding them (JPEG, downscaled) skips a PNG decode.
pub const RAW_WINDOW_FRAMES: usize = 2;

/// The last `capacity` frames of one device, by id; the newest [`RAW_WINDOW_FRAMES`] keep
/// their pixels, older ones only their PNG.
#[derive(Debug)]
pub struct FrameCache {
    capacity: usize,
    inner: Mutex<CacheInner>,
}

#[derive(Debug, Default)]
struct CacheInner {
    order: VecDeque<FrameId>,
    frames: HashMap<FrameId, Arc<CachedFrame>>,
}

impl FrameCache {
    pub fn new(capacity: usize) -> FrameCache {
        FrameCache {
            capacity: capacity.max(1),
            inner: Mutex::new(CacheInner::default()),
        }
    }

    pub fn insert(&self, frame: Arc<CachedFrame>) {
        let mut inner = self.inner.lock().unwrap_or_else(PoisonError::into_inner);
        let id = frame.meta.frame_id.clone();
        if inner.frames.insert(id.clone(), frame).is_none() {
            inner.order.push_back(id);
        }
        if let Some(old) = inner
            .order
            .len()
            .checked_sub(RAW_WINDOW_FRAMES + 1)
            .and_then(|i| inner.order.get(i))
            .and_then(|id| inner.frames.get(id))
        {
            old.mark_stale();
        }
        while inner.order.len() > self.capacity {
            if let Some(old) = inner.order.pop_front() {
                inner.frames.remove(&old);
            }
        }
    }

    pub fn get(&self, id: &FrameId) -> Option<Arc<CachedFrame>> {
        self.inner
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .frames
            .get(id)
            .cloned()
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    pub fn len(&self) -> usize {
        self.inner
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .order
            .len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mobileuse_protocol::DeviceSerial;

    fn raw(width: u32, height: u32, format: u32, header: usize, px: &[u8]) -> Vec<u8> {
        let mut bytes = Vec::new();
        bytes.extend_from_slice(&width.to_le_bytes());
        bytes.extend_from_slice(&height.to_le_bytes());
        bytes.extend_from_slice(&format.to_le_bytes());
        if header == 16 {
            bytes.extend_from_slice(&1u32.to_le_bytes());
        }
        for _ in 0..(width * height) {
            bytes.extend_from_slice(px);
        }
        bytes
    }

    #[test]
    fn raw_headers_of_both_sizes_and_formats() {
        let p = parse_raw(raw(2, 3, 1, 16, &[1, 2, 3, 4])).unwrap();
        assert_eq!((p.width, p.height), (2, 3));
        assert_eq!(&p.rgba[..4], &[1, 2, 3, 4]);
        let p = parse_raw(raw(2, 2, 1, 12, &[9, 8, 7, 6])).unwrap();
        assert_eq!(p.rgba.len(), 16);
        let p = parse_raw(raw(1, 1, 5, 16, &[1, 2, 3, 4])).unwrap();
        assert_eq!(p.rgba, vec![3, 2, 1, 4], "BGRA is swapped");
        let p = parse_raw(raw(1, 1, 2, 16, &[1, 2, 3, 0])).unwrap();
        assert_eq!(p.rgba, vec![1, 2, 3, 255], "RGBX is opaque");
        let p = parse_raw(raw(1, 1, 4, 16, &[0x00, 0xf8])).unwrap();
        assert_eq!(p.rgba, vec![255, 0, 0, 255], "RGB565 red");
        assert!(matches!(
            parse_raw(vec![0; 5]),
            Err(CaptureError::TooShort(5))
        ));
        let mut short = raw(2, 2, 1, 16, &[0, 0, 0, 0]);
        short.pop();
        assert!(matches!(
            parse_raw(short),
            Err(CaptureError::BadRawSize { .. })
        ));
    }

    fn meta(id: &str) -> FrameMeta {
        FrameMeta {
            frame_id: FrameId::new(id).unwrap(),
            device: DeviceSerial::new("x").unwrap(),
            format: ImageFormat::Png,
            width: 4,
            height: 2,
            captured_at_ms: 0,
            capture_method: "screencap-raw".into(),
            content_hash: None,
        }
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn png_round_trip_jpeg_and_downscale() {
        let pixels = Arc::new(Pixels {
            width: 4,
            height: 2,
            rgba: (0..32).map(|i| (i * 7) as u8).collect(),
        });
        let frame = CachedFrame::new(meta("f1"), pixels.clone());
        frame.compact().await.unwrap();
        let (png, w, h) = frame.render(ImageFormat::Png, None).await.unwrap();
        assert_eq!((w, h), (4, 2));
        assert_eq!(parse_png(&png).unwrap(), *pixels, "PNG is lossless");
        let (jpeg, _, _) = frame.render(ImageFormat::Jpeg, None).await.unwrap();
        assert_eq!(&jpeg[..2], &[0xff, 0xd8]);
        let (small, w, h) = frame.render(ImageFormat::Rgba8, Some(2)).await.unwrap();
        assert_eq!((w, h, small.len()), (2, 1, 8));
        assert!(frame.render(ImageFormat::Webp, None).await.is_err());
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn only_the_newest_frames_keep_their_pixels() {
        let cache = FrameCache::new(8);
        let px = Arc::new(Pixels {
            width: 4,
            height: 2,
            rgba: vec![7; 32],
        });
        let frames: Vec<_> = ["a", "b", "c", "d"]
            .iter()
            .map(|id| CachedFrame::new(meta(id), px.clone()))
            .collect();
        for f in &frames {
            cache.insert(f.clone());
            f.compact().await.unwrap();
        }
        let held: Vec<bool> = frames.iter().map(|f| f.holds_pixels()).collect();
        assert_eq!(held, vec![false, false, true, true]);
        let (png, _, _) = frames[0].render(ImageFormat::Rgba8, None).await.unwrap();
        assert_eq!(png, vec![7; 32], "old frames re-render from their PNG");
    }

    #[test]
    fn cache_keeps_the_newest() {
        let cache = FrameCache::new(2);
        let px = Arc::new(Pixels {
            width: 1,
            height: 1,
            rgba: vec![0; 4],
        });
        for id in ["a", "b", "c"] {
            cache.insert(CachedFrame::new(meta(id), px.clone()));
        }
        assert_eq!(cache.len(), 2);
        assert!(cache.get(&FrameId::new("a").unwrap()).is_none());
        assert!(cache.get(&FrameId::new("c").unwrap()).is_some());
    }
}
