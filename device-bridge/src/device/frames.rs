//! Screenshots and frames: one capture with the device's method, the settled frame (two
//! equal consecutive captures, bounded), frame ids, and the content hash below the status bar.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use mobileuse_protocol::codec::now_ms;
use mobileuse_protocol::{FrameId, FrameMeta, ImageFormat, SettleOptions, SettleReport};
use tracing::{debug, trace, warn};

use super::settle::{changed_box, next_pause_ms, Judge};
use super::{BridgeError, Device};
use crate::capture::{self, CachedFrame, CaptureError, CaptureMethod, Pixels};

/// What settling the screen took: `settle_ms` from the first capture's start to the last
/// capture's end, and how it went.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Settled {
    pub settle_ms: u32,
    pub report: SettleReport,
}

fn elapsed_ms(since: Instant) -> u32 {
    u32::try_from(since.elapsed().as_millis()).unwrap_or(u32::MAX)
}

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
        let expected = self.capture_len.load(Ordering::Relaxed);
        let bytes = self
            .adb
            .exec(
                self.serial.as_str(),
                command,
                self.config.command_timeout(),
                expected,
            )
            .await?;
        self.capture_len.store(bytes.len(), Ordering::Relaxed);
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

    /// Captures right away, then at growing pauses, until two consecutive captures agree
    /// on the region that matters (see [`super::settle`]) or the cap (`settle.max_ms`, at
    /// most `settle_limit_ms`) passes (no pause starts after it, so the settle may exceed it
    /// by one pause and one capture); the last capture becomes the frame.
    pub async fn settled_frame(
        &self,
        settle: &SettleOptions,
    ) -> Result<(Arc<CachedFrame>, Settled), BridgeError> {
        let started = Instant::now();
        let cap_ms = settle.max_ms.min(self.config.settle_limit_ms);
        let mut judge = Judge::new(self.config.settle_spinner);
        let mut last = Arc::new(self.capture_pixels().await?);
        let mut report = SettleReport {
            stable: cap_ms == 0,
            wait_ms: 0,
            captures: 1,
        };
        let mut pause_ms = 0;
        let mut last_at_ms = 0;
        while !report.stable && elapsed_ms(started) < cap_ms {
            // A whole pause even near the cap: two captures a moment apart would agree on
            // anything that moves slowly.
            pause_ms = next_pause_ms(pause_ms, settle.interval_ms);
            let paused = Instant::now();
            tokio::time::sleep(Duration::from_millis(u64::from(pause_ms))).await;
            report.wait_ms += elapsed_ms(paused);
            let next = Arc::new(self.capture_pixels().await?);
            report.captures += 1;
            let at_ms = elapsed_ms(started);
            let (a, b) = (Arc::clone(&last), Arc::clone(&next));
            let change = tokio::task::spawn_blocking(move || {
                let status_bar = mobileuse_perception::default_status_bar_px(b.height);
                changed_box(&a, &b, status_bar)
            })
            .await
            .map_err(|e| CaptureError::Encode(e.to_string()))?;
            let agreement = judge.agree(change, next.width, next.height, last_at_ms, at_ms);
            last_at_ms = at_ms;
            if let Some(why) = agreement {
                trace!(device = %self.serial, ?why, at_ms, "screen settled");
                report.stable = true;
            }
            last = next;
        }
        let settle_ms = elapsed_ms(started);
        if !report.stable {
            debug!(device = %self.serial, "screen still changing after {cap_ms} ms; using the last frame");
        }
        let frame = self.new_frame(last);
        Ok((frame, Settled { settle_ms, report }))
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
