//! Putting one device on the bus: its `act`, `capture`, `frame/*` and `info` queryables, its
//! info publication and its liveliness token. Dropping the [`Presence`] takes it all off.

use std::future::Future;
use std::sync::Arc;

use mobileuse_protocol::{
    ActionRequest, AliveToken, Bus, BusError, CaptureRequest, DeviceInfo, Envelope, ErrorCode,
    Frame, FrameId, FrameRequest, Heartbeat, LeaseReply, LeaseRequest, Message, Service,
    ServiceError,
};
use tracing::{debug, warn, Instrument};

use crate::device::{BridgeError, Device};
use crate::lease::Leases;

/// A device's presence on the bus.
#[derive(Debug)]
pub struct Presence {
    _act: Service,
    _lease: Service,
    _capture: Service,
    _info: Service,
    _frames: Service,
    _token: AliveToken,
}

fn service_error(e: &BridgeError) -> ServiceError {
    let code = match e {
        BridgeError::Rejected(_) => ErrorCode::BadRequest,
        BridgeError::ActionIdTaken(_) => ErrorCode::Forbidden,
        BridgeError::Capture(crate::capture::CaptureError::FormatUnavailable(_)) => {
            ErrorCode::BadRequest
        }
        _ => ErrorCode::Internal,
    };
    ServiceError::new(code, e.to_string())
}

/// Declares everything for `device` and publishes its info.
pub async fn present(
    bus: &Bus,
    device: Arc<Device>,
    leases: Arc<Leases>,
) -> Result<Presence, BusError> {
    let keys = bus.keys().clone();
    let serial = device.serial.clone();
    // Called inside the device span (see `bridge`); handler tasks carry it on.
    let span = tracing::Span::current();

    let act = serve_act(bus, &device, leases.clone()).await?;
    let lease = serve_lease(bus, &device, leases).await?;
    let capture = serve_device(
        bus,
        &keys.capture(&serial),
        &device,
        |d, request: Envelope<CaptureRequest>| async move {
            d.capture(request.body.settle.as_ref())
                .await
                .map_err(|e| service_error(&e))
        },
    )
    .await?;
    let info =
        serve_device(
            bus,
            &keys.device_info(&serial),
            &device,
            |d, _: Envelope<Heartbeat>| async move {
                Ok::<DeviceInfo, ServiceError>(d.info_now().await)
            },
        )
        .await?;

    let frames = serve_frames(bus, device.clone())
        .instrument(span.clone())
        .await?;
    bus.publish(&keys.device_info(&serial), device.info())
        .await?;
    let token = bus.declare_token(&keys.device_alive(&serial)).await?;
    Ok(Presence {
        _act: act,
        _lease: lease,
        _capture: capture,
        _info: info,
        _frames: frames,
        _token: token,
    })
}

/// Serves `key` for `device`: each request goes to `handler` with the device, in the span
/// current when this is called (the device's).
async fn serve_device<Req, Rep, F, Fut>(
    bus: &Bus,
    key: &str,
    device: &Arc<Device>,
    handler: F,
) -> Result<Service, BusError>
where
    Req: Message + Send + 'static,
    Rep: Message + Send + 'static,
    F: Fn(Arc<Device>, Envelope<Req>) -> Fut + Send + Sync + 'static,
    Fut: Future<Output = Result<Rep, ServiceError>> + Send + 'static,
{
    let device = device.clone();
    let span = tracing::Span::current();
    bus.serve(key, move |request| {
        handler(device.clone(), request).instrument(span.clone())
    })
    .await
}

/// [`serve_device`] with the bus and the lease table at hand in the handler.
async fn serve_leased<Req, Rep, F, Fut>(
    bus: &Bus,
    key: &str,
    device: &Arc<Device>,
    leases: Arc<Leases>,
    handler: F,
) -> Result<Service, BusError>
where
    Req: Message + Send + 'static,
    Rep: Message + Send + 'static,
    F: Fn(Arc<Device>, Bus, Arc<Leases>, Envelope<Req>) -> Fut + Send + Sync + 'static,
    Fut: Future<Output = Result<Rep, ServiceError>> + Send + 'static,
{
    let owned = bus.clone();
    serve_device(bus, key, device, move |d, request| {
        handler(d, owned.clone(), leases.clone(), request)
    })
    .await
}

/// `device/{serial}/act`: an action, unless another holder has the phone's lease.
async fn serve_act(
    bus: &Bus,
    device: &Arc<Device>,
    leases: Arc<Leases>,
) -> Result<Service, BusError> {
    let key = bus.keys().act(&device.serial);
    serve_leased(
        bus,
        &key,
        device,
        leases,
        |d, bus, leases, request: Envelope<ActionRequest>| async move {
            leases
                .allows(&bus, &d.serial, &request.body.action_id)
                .await?;
            d.act(&request.sender, request.body).await.map_err(|e| {
                if let BridgeError::ActionIdTaken(taken) = &e {
                    warn!(
                        action_id = %taken.action_id,
                        refused = %request.sender,
                        owner = %taken.owner,
                        "refused an action id another sender used first"
                    );
                }
                service_error(&e)
            })
        },
    )
    .await
}

/// `device/{serial}/lease`: take the phone for a holder, or give it back.
async fn serve_lease(
    bus: &Bus,
    device: &Arc<Device>,
    leases: Arc<Leases>,
) -> Result<Service, BusError> {
    let key = bus.keys().lease(&device.serial);
    serve_leased(
        bus,
        &key,
        device,
        leases,
        |d, bus, leases, request: Envelope<LeaseRequest>| async move {
            let LeaseRequest { holder, release } = request.body;
            let holder = leases
                .request(&bus, &d.serial, &holder, &request.sender, release)
                .await?;
            Ok(LeaseReply { holder })
        },
    )
    .await
}

/// `device/{serial}/frame/*`: the frame id comes from the key each query was sent to.
async fn serve_frames(bus: &Bus, device: Arc<Device>) -> Result<Service, BusError> {
    let keys = bus.keys().clone();
    let span = tracing::Span::current();
    bus.serve_keyed(
        &keys.frames(&device.serial),
        move |key, request: Envelope<FrameRequest>| {
            let device = device.clone();
            let frame_id = keys.parse_frame(&key).map(|(_, frame_id)| frame_id);
            async move { answer_frame(&device, &key, frame_id, request.body).await }
                .instrument(span.clone())
        },
    )
    .await
}

async fn answer_frame(
    device: &Device,
    key: &str,
    frame_id: Option<FrameId>,
    request: FrameRequest,
) -> Result<Frame, ServiceError> {
    let frame_id = frame_id.ok_or_else(|| {
        ServiceError::new(
            ErrorCode::BadRequest,
            format!("{key} does not name a frame id"),
        )
    })?;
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
        .render(&request)
        .await
        .map_err(|e| service_error(&BridgeError::Capture(e)))?;
    debug!(%frame_id, bytes = bytes.len(), format = ?request.format, "frame served");
    let bytes = Arc::unwrap_or_clone(bytes);
    let mut meta = cached.meta.clone();
    meta.format = request.format;
    meta.width = width;
    meta.height = height;
    Ok(Frame { meta, bytes })
}
