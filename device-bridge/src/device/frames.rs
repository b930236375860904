//! Screenshots and frames: one capture with the device's method, the settled frame (two
//! equal consecutive captures, bounded), frame ids, and the content hash below the status bar.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use mobileuse_protocol::codec::now_ms;
use mobileuse_protocol::{FrameId, FrameMeta, ImageFormat, SettleOptions};
use tracing::{debug, warn};

use super::{BridgeError, Device};
use crate::capture::{self, CachedFrame, CaptureError, CaptureMethod, Pixels};

/// Frame ids are `{prefix}-{n}`, with a prefix per bridge start so ids stay unique.
pub(super) fn frame_prefix() -> String {
    let ms = now_ms();
    format!("f{ms:x}")
}

impl Device {
    /// One screenshot with `method`: `exec:screencap` (raw pixels) or `exec:screencap -p`
    /// (PNG), decoded on a blocking thread.
    pub(super) async fn capture_with(&self, method: CaptureMethod) -> Result<Pixels, BridgeError> {
        let command = match method {
            CaptureMethod::Raw => "screencap",
            CaptureMethod::Png => "screencap -p",
        };
        let bytes = self
            .adb
            .exec(self.serial.as_str(), command, self.config.command_timeout())
            .await?;
        Ok(tokio::task::spawn_blocking(move || match method {
            CaptureMethod::Raw => capture::parse_raw(bytes),
            CaptureMethod::Png => capture::parse_png(&bytes),
        })
        .await
        .map_err(|e| CaptureError::Encode(e.to_string()))??)
    }

    /// One screenshot with the device's capture method.
    pub async fn capture_pixels(&self) -> Result<Pixels, BridgeError> {
        self.capture_with(self.capture_method).await
    }

    pub fn capture_method(&self) -> CaptureMethod {
        self.capture_method
    }

    /// Puts `pixels` in the cache as a new frame (its PNG is made in the background).
    fn new_frame(&self, pixels: Arc<Pixels>) -> Arc<CachedFrame> {
        let n = self.frame_seq.fetch_add(1, Ordering::Relaxed) + 1;
        let frame_id = FrameId::new(format!("{}-{n}", self.frame_prefix))
            .unwrap_or_else(|_| FrameId::random());
        let meta = FrameMeta {
            frame_id,
            device: self.serial.clone(),
            format: ImageFormat::Png,
            width: pixels.width,
            height: pixels.height,
            captured_at_ms: now_ms(),
            capture_method: self.capture_method.as_str().to_owned(),
            content_hash: Some(content_hash(&pixels)),
        };
        let frame = CachedFrame::new(meta, pixels);
        self.frames.insert(frame.clone());
        let background = frame.clone();
        tokio::spawn(async move {
            if let Err(e) = background.compact().await {
                warn!("cannot encode frame {}: {e}", background.meta.frame_id);
            }
        });
        frame
    }

    /// Captures until two consecutive frames are equal or `settle.max_ms` passes; the last
    /// capture becomes a frame. Returns it with the time spent.
    pub async fn settled_frame(
        &self,
        settle: &SettleOptions,
    ) -> Result<(Arc<CachedFrame>, u32), BridgeError> {
        let started = Instant::now();
        let max = Duration::from_millis(u64::from(settle.max_ms.min(self.config.settle_limit_ms)));
        let interval = Duration::from_millis(u64::from(settle.interval_ms));
        let mut last = self.capture_pixels().await?;
        let mut stable = max.is_zero();
        while !stable && started.elapsed() < max {
            tokio::time::sleep(interval.min(max.saturating_sub(started.elapsed()))).await;
            let next = self.capture_pixels().await?;
            stable = next == last;
            last = next;
        }
        if !stable {
            debug!(device = %self.serial, "screen still changing after {} ms; using the last frame", max.as_millis());
        }
        let frame = self.new_frame(Arc::new(last));
        Ok((frame, started.elapsed().as_millis() as u32))
    }

    /// A fresh frame, settled if asked.
    pub async fn capture(&self, settle: Option<&SettleOptions>) -> Result<FrameMeta, BridgeError> {
        let frame = match settle {
            Some(s) => self.settled_frame(s).await?.0,
            None => self.new_frame(Arc::new(self.capture_pixels().await?)),
        };
        Ok(frame.meta.clone())
    }
}

/// A hash of the pixels below the status bar (the rows
/// [`mobileuse_perception::default_status_bar_px`] gives, the strip perception's
/// no-visible-change test ignores), so that two captures of the same screen hash equal
/// although the clock ticks. FNV-1a over 8-byte words: stable across runs and builds, a few
/// milliseconds for a 1080x2400 frame.
pub fn content_hash(pixels: &Pixels) -> u64 {
    let status_bar_rows = mobileuse_perception::default_status_bar_px(pixels.height) as usize;
    let start = (status_bar_rows * pixels.width as usize * 4).min(pixels.rgba.len());
    let body = &pixels.rgba[start..];
    let mut hash: u64 =
        0xcbf2_9ce4_8422_2325 ^ u64::from(pixels.width) ^ (u64::from(pixels.height) << 32);
    let mut words = body.chunks_exact(8);
    for word in &mut words {
        let mut w = [0u8; 8];
        w.copy_from_slice(word);
        hash = (hash ^ u64::from_le_bytes(w)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    for &b in words.remainder() {
        hash = (hash ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_content_hash_ignores_the_status_bar_only() {
        let (width, height) = (10u32, 100u32);
        let blank = Pixels {
            width,
            height,
            rgba: vec![0; (width * height * 4) as usize],
        };
        let mut clock = blank.clone();
        clock.rgba[4] = 255; // row 0: the status bar
        let mut body = blank.clone();
        body.rgba[(50 * width * 4) as usize] = 255;
        assert_eq!(content_hash(&blank), content_hash(&clock));
        assert_ne!(content_hash(&blank), content_hash(&body));
    }
}
