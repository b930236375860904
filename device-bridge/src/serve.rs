//! Putting one device on the bus: its `act`, `capture`, `frame/*` and `info` queryables, its
//! info publication and its liveliness token. Dropping the [`Presence`] takes it all off.

use std::sync::Arc;

use mobileuse_protocol::{
    ActionRequest, Bus, BusError, CaptureRequest, DeviceInfo, Envelope, ErrorCode, Frame, FrameId,
    FrameRequest, Heartbeat, Service, ServiceError,
};
use tracing::{debug, warn, Instrument};

use crate::device::{BridgeError, Device};

/// A device's presence on the bus.
#[derive(Debug)]
pub struct Presence {
    _act: Service,
    _capture: Service,
    _info: Service,
    frames: tokio::task::JoinHandle<()>,
    _token: zenoh::liveliness::LivelinessToken,
}

impl Drop for Presence {
    fn drop(&mut self) {
        self.frames.abort();
    }
}

fn service_error(e: &BridgeError) -> ServiceError {
    let code = match e {
        BridgeError::Rejected(_) => ErrorCode::BadRequest,
        BridgeError::Capture(crate::capture::CaptureError::FormatUnavailable(_)) => {
            ErrorCode::BadRequest
        }
        _ => ErrorCode::Internal,
    };
    ServiceError::new(code, e.to_string())
}

/// Declares everything for `device` and publishes its info.
pub async fn present(bus: &Bus, device: Arc<Device>) -> Result<Presence, BusError> {
    let keys = bus.keys().clone();
    let serial = device.serial.clone();
    // Called inside the device span (see `bridge`); handler tasks carry it on.
    let span = tracing::Span::current();

    let d = device.clone();
    let act_span = span.clone();
    let act = bus
        .serve(
            &keys.act(&serial),
            move |request: Envelope<ActionRequest>| {
                let d = d.clone();
                async move { Ok::<_, ServiceError>(d.act(request.body).await) }
                    .instrument(act_span.clone())
            },
        )
        .await?;

    let d = device.clone();
    let capture_span = span.clone();
    let capture = bus
        .serve(
            &keys.capture(&serial),
            move |request: Envelope<CaptureRequest>| {
                let d = d.clone();
                async move {
                    d.capture(request.body.settle.as_ref())
                        .await
                        .map_err(|e| service_error(&e))
                }
                .instrument(capture_span.clone())
            },
        )
        .await?;

    let d = device.clone();
    let info = bus
        .serve(&keys.device_info(&serial), move |_: Envelope<Heartbeat>| {
            let d = d.clone();
            async move { Ok::<DeviceInfo, ServiceError>(d.info()) }
        })
        .await?;

    let frames = serve_frames(bus, device.clone())
        .instrument(span.clone())
        .await?;
    bus.publish(&keys.device_info(&serial), device.info())
        .await?;
    let token = bus.declare_token(&keys.device_alive(&serial)).await?;
    Ok(Presence {
        _act: act,
        _capture: capture,
        _info: info,
        frames,
        _token: token,
    })
}

/// `device/{serial}/frame/*`: the reply depends on the frame id in the key, which
/// [`Bus::serve`] does not hand to its handler, so this one reads the query itself (through
/// the protocol's codec).
async fn serve_frames(
    bus: &Bus,
    device: Arc<Device>,
) -> Result<tokio::task::JoinHandle<()>, BusError> {
    let key = bus.keys().frames(&device.serial);
    let queryable = bus
        .session()
        .declare_queryable(key)
        .await
        .map_err(|e| BusError::Zenoh(e.to_string()))?;
    let bus = bus.clone();
    let span = tracing::Span::current();
    Ok(tokio::spawn(
        async move {
            while let Ok(query) = queryable.recv_async().await {
                let device = device.clone();
                let bus = bus.clone();
                tokio::spawn(
                    async move {
                        let key = query.key_expr().as_str().to_owned();
                        let result = answer_frame(
                            &device,
                            &key,
                            query.payload().map(|p| p.to_bytes().into_owned()),
                        )
                        .await;
                        let sent = match result {
                            Ok(frame) => match mobileuse_protocol::encode(&bus.envelope(frame)) {
                                Ok(bytes) => query
                                    .reply(query.key_expr().clone(), bytes)
                                    .await
                                    .map_err(|e| e.to_string()),
                                Err(e) => Err(e.to_string()),
                            },
                            Err(error) => match mobileuse_protocol::encode(&bus.envelope(error)) {
                                Ok(bytes) => {
                                    query.reply_err(bytes).await.map_err(|e| e.to_string())
                                }
                                Err(e) => Err(e.to_string()),
                            },
                        };
                        if let Err(e) = sent {
                            warn!(%key, "could not send the frame reply: {e}");
                        }
                    }
                    .in_current_span(),
                );
            }
        }
        .instrument(span),
    ))
}

async fn answer_frame(
    device: &Device,
    key: &str,
    payload: Option<Vec<u8>>,
) -> Result<Frame, ServiceError> {
    let request = match payload
        .as_deref()
        .map(mobileuse_protocol::decode::<FrameRequest>)
    {
        Some(Ok(env)) => env.body,
        Some(Err(e)) => return Err(ServiceError::new(ErrorCode::BadRequest, e.to_string())),
        None => FrameRequest {
            format: mobileuse_protocol::ImageFormat::Png,
            max_side: None,
        },
    };
    let chunk = key.rsplit('/').next().unwrap_or_default();
    let frame_id = FrameId::new(chunk)
        .map_err(|e| ServiceError::new(ErrorCode::BadRequest, format!("{key}: {e}")))?;
    let cached = device.frames.get(&frame_id).ok_or_else(|| {
        ServiceError::new(
            ErrorCode::Unavailable,
            format!(
                "frame {frame_id} is not (or no longer) held for {}; the bridge keeps the last {} frames per device; capture a new one on device/{}/capture",
                device.serial,
                device.frames.capacity(),
                device.serial
            ),
        )
    })?;
    let (bytes, width, height) = cached
        .render(request.format, request.max_side)
        .await
        .map_err(|e| service_error(&BridgeError::Capture(e)))?;
    debug!(%frame_id, bytes = bytes.len(), "frame served");
    let mut meta = cached.meta.clone();
    meta.format = request.format;
    meta.width = width;
    meta.height = height;
    Ok(Frame { meta, bytes })
}
