//! `mobileuse screenshot --device SERIAL -o FILE`: a fresh frame saved to a file.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use mobileuse_protocol::{Bus, Device, DeviceSerial, FrameMeta, FrameRequest};

#[derive(Debug, clap::Args)]
pub struct ScreenshotArgs {
    /// The device's serial.
    #[arg(long)]
    pub device: String,
    /// Where to write the image; `.jpg`/`.jpeg` saves JPEG, anything else PNG.
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// Downscale so the longer side is at most this many pixels.
    #[arg(long)]
    pub max_side: Option<u32>,
    /// Deadline for each answer from the bridge.
    #[arg(long, default_value_t = 30_000)]
    pub timeout_ms: u64,
}

pub async fn run(bus: &Bus, args: ScreenshotArgs) -> anyhow::Result<FrameMeta> {
    let device = DeviceSerial::new(args.device.clone())
        .with_context(|| format!("--device {:?}", args.device))?;
    let phone =
        Device::new(bus, device.clone()).with_timeout(Duration::from_millis(args.timeout_ms));
    let meta = phone
        .capture(None)
        .await
        .with_context(|| format!("cannot capture {device}; see `mobileuse devices`"))?;
    let extension = args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let request = if matches!(extension.as_str(), "jpg" | "jpeg") {
        FrameRequest::jpeg(FrameRequest::DEFAULT_JPEG_QUALITY)
    } else {
        FrameRequest::png()
    };
    let frame = phone
        .frame(&meta.frame_id, request.max_side(args.max_side))
        .await
        .with_context(|| format!("cannot fetch frame {}", meta.frame_id))?;
    tokio::fs::write(&args.output, &frame.bytes)
        .await
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    eprintln!(
        "{}: {}x{} {:?}, {} bytes, frame {} ({})",
        args.output.display(),
        frame.meta.width,
        frame.meta.height,
        frame.meta.format,
        frame.bytes.len(),
        frame.meta.frame_id,
        frame.meta.capture_method
    );
    Ok(frame.meta)
}
