//! Screenshots: parsing raw `screencap` output, comparing frames for the settle wait,
//! serving a frame in the form asked (PNG, JPEG, raw RGBA; resized), each form encoded once,
//! and the bounded per-device frame cache.
//!
//! Raw `screencap` (over `exec:`) sends a small header (width, height, pixel format and,
//! from Android 9, a colour space: 16 bytes; 12 bytes before) followed by the pixels, so the
//! device does no compression; the host encodes, off the async workers.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex, PoisonError};

use mobileuse_perception::encode;
use mobileuse_protocol::{FrameId, FrameMeta, FrameRequest, ImageFormat};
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

impl From<encode::EncodeError> for CaptureError {
    fn from(e: encode::EncodeError) -> Self {
        CaptureError::Encode(e.to_string())
    }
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

/// The size a request asks for: its exact `size` if any, else the frame's own; then fitted
/// into `max_side` (never enlarged by it).
pub fn requested_size(width: u32, height: u32, request: &FrameRequest) -> (u32, u32) {
    let (w, h) = request
        .size
        .filter(|s| s.width > 0 && s.height > 0)
        .map_or((width, height), |s| (s.width, s.height));
    match request.max_side {
        Some(max) => encode::fit(w, h, max),
        None => (w, h),
    }
}

/// Encodes `pixels` as `request` asks (resized first if it asks another size). CPU-heavy:
/// call from `spawn_blocking`.
pub fn encode(pixels: &Pixels, request: &FrameRequest) -> Result<Vec<u8>, CaptureError> {
    let (width, height) = requested_size(pixels.width, pixels.height, request);
    let resized;
    let rgba = if (width, height) == (pixels.width, pixels.height) {
        pixels.rgba.as_slice()
    } else {
        resized = encode::resize(&pixels.rgba, pixels.width, pixels.height, width, height)?;
        resized.as_slice()
    };
    Ok(match request.format {
        ImageFormat::Rgba8 => rgba.to_vec(),
        ImageFormat::Png => encode::png(rgba, width, height)?,
        ImageFormat::Jpeg => encode::jpeg(rgba, width, height, request.jpeg_quality())?,
        ImageFormat::Webp => return Err(CaptureError::FormatUnavailable(ImageFormat::Webp)),
    })
}

/// One encoded form of a frame: format, quality (JPEG only) and size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct VariantKey {
    format: ImageFormat,
    quality: u8,
    width: u32,
    height: u32,
}

/// How many encoded forms a frame keeps besides its PNG (the operator's and the reflectors'
/// JPEG, a console thumbnail, ...); the oldest goes first.
pub const VARIANTS_PER_FRAME: usize = 4;

type Variant = Arc<OnceCell<Arc<Vec<u8>>>>;

/// One cached frame: its metadata, the pixels while they are fresh, the lossless PNG (made
/// in the background right after capture; the pixels are then dropped once the frame is
/// stale) and the forms readers asked for, each encoded once however many ask.
#[derive(Debug)]
pub struct CachedFrame {
    pub meta: FrameMeta,
    pixels: Mutex<Option<Arc<Pixels>>>,
    png: OnceCell<Arc<Vec<u8>>>,
    variants: Mutex<VecDeque<(VariantKey, Variant)>>,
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
            variants: Mutex::new(VecDeque::new()),
            stale: std::sync::atomic::AtomicBool::new(false),
        })
    }

    fn fresh_pixels(&self) -> Option<Arc<Pixels>> {
        self.pixels
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// The pixels: held ones, or decoded from the PNG once they were dropped.
    async fn pixels(&self) -> Result<Arc<Pixels>, CaptureError> {
        if let Some(pixels) = self.fresh_pixels() {
            return Ok(pixels);
        }
        let png = self.png().await?;
        let pixels = tokio::task::spawn_blocking(move || parse_png(&png))
            .await
            .map_err(|e| CaptureError::Encode(e.to_string()))??;
        Ok(Arc::new(pixels))
    }

    /// The lossless PNG, encoded once (on a blocking thread).
    pub async fn png(&self) -> Result<Arc<Vec<u8>>, CaptureError> {
        self.png
            .get_or_try_init(|| async {
                let pixels = self.fresh_pixels().ok_or_else(|| {
                    CaptureError::Encode("frame pixels were dropped before encoding".into())
                })?;
                let encoded =
                    tokio::task::spawn_blocking(move || encode(&pixels, &FrameRequest::png()))
                        .await
                        .map_err(|e| CaptureError::Encode(e.to_string()))??;
                Ok(Arc::new(encoded))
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

    /// The cell of one encoded form, made empty if new (the oldest form beyond
    /// [`VARIANTS_PER_FRAME`] is forgotten).
    fn variant(&self, key: VariantKey) -> Variant {
        let mut variants = self.variants.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((_, cell)) = variants.iter().find(|(k, _)| *k == key) {
            return cell.clone();
        }
        let cell = Variant::default();
        variants.push_back((key, cell.clone()));
        while variants.len() > VARIANTS_PER_FRAME {
            variants.pop_front();
        }
        cell
    }

    /// Forgets the encoded forms (the frame left the variant window).
    pub fn forget_variants(&self) {
        self.variants
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clear();
    }

    /// How many encoded forms are kept now (besides the PNG).
    pub fn variants(&self) -> usize {
        self.variants
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .len()
    }

    /// The frame in the form `request` asks: `(bytes, width, height)`. The full-size PNG is
    /// the lossless copy every frame has; raw pixels are the held ones (or the PNG decoded);
    /// every other form is encoded once and kept, so the second reader of a form gets the
    /// first one's bytes.
    pub async fn render(
        &self,
        request: &FrameRequest,
    ) -> Result<(Arc<Vec<u8>>, u32, u32), CaptureError> {
        let (width, height) = requested_size(self.meta.width, self.meta.height, request);
        let own_size = (width, height) == (self.meta.width, self.meta.height);
        match request.format {
            ImageFormat::Webp => return Err(CaptureError::FormatUnavailable(request.format)),
            ImageFormat::Png if own_size => return Ok((self.png().await?, width, height)),
            ImageFormat::Rgba8 if own_size => {
                let pixels = self.pixels().await?;
                return Ok((Arc::new(pixels.rgba.clone()), width, height));
            }
            _ => {}
        }
        let key = VariantKey {
            format: request.format,
            quality: if request.format == ImageFormat::Jpeg {
                request.jpeg_quality()
            } else {
                0
            },
            width,
            height,
        };
        let cell = self.variant(key);
        let bytes = cell
            .get_or_try_init(|| async {
                let pixels = self.pixels().await?;
                let request = request.clone();
                let encoded = tokio::task::spawn_blocking(move || encode(&pixels, &request))
                    .await
                    .map_err(|e| CaptureError::Encode(e.to_string()))??;
                Ok::<_, CaptureError>(Arc::new(encoded))
            })
            .await?
            .clone();
        Ok((bytes, width, height))
    }
}

/// Frames whose raw pixels stay in memory (the ones callers fetch right after an action),
/// so re-encoding them (JPEG, downscaled) skips a PNG decode.
pub const RAW_WINDOW_FRAMES: usize = 2;

/// Frames that keep their encoded forms besides the PNG: the last steps' after-frames, which
/// the trajectory and global reflectors send their models; older frames keep only the PNG
/// (a form asked of one again is made again from it).
pub const VARIANT_WINDOW_FRAMES: usize = 16;

/// The last `capacity` frames of one device, by id; the newest [`RAW_WINDOW_FRAMES`] keep
/// their pixels, the newest [`VARIANT_WINDOW_FRAMES`] their encoded forms, older ones only
/// their PNG.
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

impl CacheInner {
    /// The frame that the newest insert pushed out of the newest `window`.
    fn just_left(&self, window: usize) -> Option<&Arc<CachedFrame>> {
        let i = self.order.len().checked_sub(window + 1)?;
        self.frames.get(self.order.get(i)?)
    }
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
        if let Some(old) = inner.just_left(RAW_WINDOW_FRAMES) {
            old.mark_stale();
        }
        if let Some(old) = inner.just_left(VARIANT_WINDOW_FRAMES) {
            old.forget_variants();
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
        let (png, w, h) = frame.render(&FrameRequest::png()).await.unwrap();
        assert_eq!((w, h), (4, 2));
        assert_eq!(parse_png(&png).unwrap(), *pixels, "PNG is lossless");
        let (jpeg, _, _) = frame.render(&FrameRequest::jpeg(80)).await.unwrap();
        assert_eq!(&jpeg[..2], &[0xff, 0xd8]);
        let small = FrameRequest::rgba().max_side(Some(2));
        let (small, w, h) = frame.render(&small).await.unwrap();
        assert_eq!((w, h, small.len()), (2, 1, 8));
        let webp = FrameRequest {
            format: ImageFormat::Webp,
            ..FrameRequest::png()
        };
        assert!(frame.render(&webp).await.is_err());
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
        let (raw, _, _) = frames[0].render(&FrameRequest::rgba()).await.unwrap();
        assert_eq!(*raw, vec![7; 32], "old frames re-render from their PNG");
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn each_form_is_encoded_once_and_a_few_are_kept() {
        let pixels = Arc::new(Pixels {
            width: 40,
            height: 20,
            rgba: (0..3200).map(|i| (i % 251) as u8).collect(),
        });
        let frame = CachedFrame::new(meta("f1"), pixels);
        let jpeg = FrameRequest::jpeg(80);
        let (a, b) = tokio::join!(frame.render(&jpeg), frame.render(&jpeg));
        let (a, b) = (a.unwrap().0, b.unwrap().0);
        assert!(
            Arc::ptr_eq(&a, &b),
            "two readers of one form share its bytes"
        );
        let sized = FrameRequest::jpeg(80).sized(Some(mobileuse_protocol::Size {
            width: 56,
            height: 28,
        }));
        let (_, w, h) = frame.render(&sized).await.unwrap();
        assert_eq!((w, h), (56, 28), "an exact size, even a larger one");
        for q in [10, 20, 30, 40, 50] {
            frame.render(&FrameRequest::jpeg(q)).await.unwrap();
        }
        assert_eq!(frame.variants(), VARIANTS_PER_FRAME);
        let (c, _, _) = frame.render(&FrameRequest::jpeg(80)).await.unwrap();
        assert!(
            !Arc::ptr_eq(&a, &c),
            "the oldest form was forgotten and made again"
        );
        assert_eq!(*a, *c, "the same bytes again");
    }

    #[tokio::test(flavor = "multi_thread")]
    async fn old_frames_keep_only_their_png() {
        let cache = FrameCache::new(64);
        let px = Arc::new(Pixels {
            width: 4,
            height: 2,
            rgba: vec![9; 32],
        });
        let mut frames = Vec::new();
        for n in 0..VARIANT_WINDOW_FRAMES {
            let frame = CachedFrame::new(meta(&format!("f{n}")), px.clone());
            cache.insert(frame.clone());
            frame.render(&FrameRequest::jpeg(80)).await.unwrap();
            frames.push(frame);
        }
        let kept: Vec<usize> = frames.iter().map(|f| f.variants()).collect();
        assert_eq!(kept[0], 1, "the oldest is still in the window");
        let next = CachedFrame::new(meta("next"), px.clone());
        cache.insert(next);
        assert_eq!(frames[0].variants(), 0, "left the window: its JPEG is gone");
        assert_eq!(frames[1].variants(), 1);
        let (png, _, _) = frames[0].render(&FrameRequest::png()).await.unwrap();
        assert_eq!(parse_png(&png).unwrap().rgba, vec![9; 32], "its PNG stays");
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
