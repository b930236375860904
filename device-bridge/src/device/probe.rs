//! What a phone is: model, Android version, screen size and density, launchable apps, and
//! whether raw `screencap` works, read from `getprop`, `wm` and `cmd package`.

use std::sync::atomic::{AtomicU64, AtomicUsize};
use std::sync::{Arc, Mutex, PoisonError};

use mobileuse_protocol::{AppInfo, DeviceInfo, DeviceSerial, DeviceState, InstanceId, Size};
use tracing::warn;

use super::frames::frame_prefix;
use super::{first_line, BridgeError, Device};
use crate::adb::{AdbClient, ShellProtocol};
use crate::apps;
use crate::capture::{CaptureMethod, FrameCache};
use crate::config::BridgeConfig;
use crate::once::OnceTable;

/// `Physical size: 1080x2400` (and an `Override size:` line that wins when present).
pub fn parse_wm_size(text: &str) -> Option<Size> {
    let pick = text
        .lines()
        .find(|l| l.starts_with("Override size:"))
        .or_else(|| text.lines().find(|l| l.starts_with("Physical size:")))?;
    let (w, h) = pick.split(':').nth(1)?.trim().split_once('x')?;
    Some(Size {
        width: w.trim().parse().ok()?,
        height: h.trim().parse().ok()?,
    })
}

/// `Physical density: 420` (and `Override density:`).
pub fn parse_wm_density(text: &str) -> Option<u32> {
    let pick = text
        .lines()
        .find(|l| l.starts_with("Override density:"))
        .or_else(|| text.lines().find(|l| l.starts_with("Physical density:")))?;
    pick.split(':').nth(1)?.trim().parse().ok()
}

/// The last `pkg/activity` token of `cmd package resolve-activity --brief` or each of
/// `query-activities --brief`.
pub fn parse_components(text: &str) -> Vec<(String, String)> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.contains(' ') && !l.contains('='))
        .filter_map(|l| l.split_once('/'))
        .filter(|(p, a)| !p.is_empty() && !a.is_empty() && p.contains('.'))
        .map(|(p, a)| (p.to_owned(), a.to_owned()))
        .collect()
}

impl Device {
    /// Reads what the phone is (model, screen, packages, fastest capture method).
    pub async fn probe(
        adb: AdbClient,
        serial: DeviceSerial,
        config: Arc<BridgeConfig>,
        once: Arc<OnceTable>,
        bridge: InstanceId,
    ) -> Result<Device, BridgeError> {
        let timeout = config.command_timeout();
        let features = adb.features(serial.as_str(), timeout).await?;
        let shell_protocol = if features.iter().any(|f| f == "shell_v2") {
            ShellProtocol::V2
        } else {
            ShellProtocol::V1
        };
        let mut device = Device {
            serial: serial.clone(),
            adb,
            shell_protocol,
            frames: FrameCache::new(config.frame_cache_frames),
            config,
            capture_method: CaptureMethod::Raw,
            info: Mutex::new(DeviceInfo {
                serial: serial.clone(),
                state: DeviceState::Online,
                model: String::new(),
                android_version: String::new(),
                sdk: 0,
                screen: Size {
                    width: 0,
                    height: 0,
                },
                density: 0,
                capture_method: String::new(),
                apps: Vec::new(),
                bridge,
                clock: None,
                foreground: None,
            }),
            once,
            act_lock: tokio::sync::Mutex::new(()),
            frame_seq: AtomicU64::new(0),
            frame_prefix: frame_prefix(),
            capture_len: AtomicUsize::new(0),
        };
        let (model, release, sdk, size, density) = tokio::join!(
            device.shell_ok("getprop ro.product.model"),
            device.shell_ok("getprop ro.build.version.release"),
            device.shell_ok("getprop ro.build.version.sdk"),
            device.shell_ok("wm size"),
            device.shell_ok("wm density"),
        );
        let screen = parse_wm_size(&size?).ok_or(BridgeError::Probe {
            what: "the screen size",
            detail: "`wm size` printed no `Physical size: WxH`".into(),
        })?;
        let density = parse_wm_density(&density?).unwrap_or(0);
        let apps = device.installed_apps().await?;
        device.capture_method = match device.capture_with(CaptureMethod::Raw).await {
            Ok(_) => CaptureMethod::Raw,
            Err(e) => {
                warn!(device = %serial, "raw screencap does not work ({e}); falling back to the slower `screencap -p`");
                CaptureMethod::Png
            }
        };
        {
            let mut info = device.info.lock().unwrap_or_else(PoisonError::into_inner);
            info.model = first_line(&model?);
            info.android_version = first_line(&release?);
            info.sdk = first_line(&sdk?).parse().unwrap_or(0);
            info.screen = screen;
            info.density = density;
            info.capture_method = device.capture_method.as_str().to_owned();
            info.apps = apps;
        }
        Ok(device)
    }

    async fn installed_apps(&self) -> Result<Vec<AppInfo>, BridgeError> {
        let listing = self.shell_ok("pm list packages").await?;
        let mut packages: Vec<String> = listing
            .lines()
            .filter_map(|l| l.trim().strip_prefix("package:"))
            .map(str::to_owned)
            .collect();
        packages.sort();
        packages.dedup();
        // One call on phones that have it; else one resolve-activity per package.
        let mut launchers: Vec<(String, String)> = match self
            .shell_ok("cmd package query-activities --brief -a android.intent.action.MAIN -c android.intent.category.LAUNCHER")
            .await
        {
            Ok(text) => parse_components(&text),
            Err(_) => Vec::new(),
        };
        if launchers.is_empty() {
            let semaphore = Arc::new(tokio::sync::Semaphore::new(8));
            let lookups = packages.iter().map(|package| {
                let semaphore = semaphore.clone();
                async move {
                    let _permit = semaphore.acquire().await.ok()?;
                    let text = self
                        .shell_ok(&format!(
                            "cmd package resolve-activity --brief -c android.intent.category.LAUNCHER {package}"
                        ))
                        .await
                        .ok()?;
                    parse_components(&text).into_iter().find(|(p, _)| p == package)
                }
            });
            launchers = futures::future::join_all(lookups)
                .await
                .into_iter()
                .flatten()
                .collect();
        }
        Ok(packages
            .into_iter()
            .map(|package| {
                let launch_activity = launchers
                    .iter()
                    .find(|(p, _)| *p == package)
                    .map(|(_, a)| a.clone());
                let label = launch_activity.as_ref().map(|_| apps::label_for(&package));
                AppInfo {
                    package,
                    label,
                    launch_activity,
                }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wm_output_parses() {
        assert_eq!(
            parse_wm_size("Physical size: 1080x2400\n"),
            Some(Size {
                width: 1080,
                height: 2400
            })
        );
        assert_eq!(
            parse_wm_size("Physical size: 1080x2400\nOverride size: 720x1600\n"),
            Some(Size {
                width: 720,
                height: 1600
            })
        );
        assert_eq!(parse_wm_size("Error"), None);
        assert_eq!(parse_wm_density("Physical density: 420\n"), Some(420));
    }

    #[test]
    fn components_parse() {
        let text = "priority=0 preferredOrder=0 match=0x108000 specificIndex=-1 isDefault=false\ncom.android.settings/.Settings\n";
        assert_eq!(
            parse_components(text),
            vec![("com.android.settings".into(), ".Settings".into())]
        );
        assert!(parse_components("No activity found\n").is_empty());
    }
}
