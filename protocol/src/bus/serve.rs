//! Serving queries: each request checked against its limits before the handler sees it, and
//! answered with the handler's reply or its [`ServiceError`].

use std::future::Future;
use std::sync::Arc;

use tracing::warn;
use zenoh::query::Query;

use super::{zerr, Bus, BusError};
use crate::codec::{self, Envelope, Sender};
use crate::limits;
use crate::messages::{ErrorCode, Message, ServiceError};

impl Bus {
    /// Serves `Req -> Rep` queries on `key` until the returned [`Service`] is dropped. Each
    /// query runs in its own task, so a slow request does not hold up the next. The handler
    /// sees only requests within their limits ([`crate::limits`]): a payload over `Req`'s
    /// byte limit is answered `BadRequest` before it is read, and one with a field over its
    /// limit after it is decoded.
    pub async fn serve<Req, Rep, F, Fut>(&self, key: &str, handler: F) -> Result<Service, BusError>
    where
        Req: Message + Send + 'static,
        Rep: Message + Send + 'static,
        F: Fn(Envelope<Req>) -> Fut + Send + Sync + 'static,
        Fut: Future<Output = Result<Rep, ServiceError>> + Send + 'static,
    {
        self.serve_keyed(key, move |_key, request| handler(request))
            .await
    }

    /// Like [`Bus::serve`], for a `key` with wildcards: the handler also gets the concrete key
    /// the query was sent to (e.g. which frame id of `device/{serial}/frame/*`).
    pub async fn serve_keyed<Req, Rep, F, Fut>(
        &self,
        key: &str,
        handler: F,
    ) -> Result<Service, BusError>
    where
        Req: Message + Send + 'static,
        Rep: Message + Send + 'static,
        F: Fn(String, Envelope<Req>) -> Fut + Send + Sync + 'static,
        Fut: Future<Output = Result<Rep, ServiceError>> + Send + 'static,
    {
        let queryable = self
            .session
            .declare_queryable(key.to_owned())
            .await
            .map_err(zerr)?;
        let handler = Arc::new(handler);
        let sender = self.sender.clone();
        let task = tokio::spawn(async move {
            while let Ok(query) = queryable.recv_async().await {
                let handler = handler.clone();
                let sender = sender.clone();
                tokio::spawn(async move {
                    let key = query.key_expr().as_str().to_owned();
                    let result = match read_request::<Req>(query.payload()).await {
                        Ok(request) => handler(key, request).await,
                        Err(error) => {
                            warn!(%key, "refused a {} request: {}", Req::KIND, error.message);
                            Err(error)
                        }
                    };
                    if let Err(e) = answer(&query, sender, result).await {
                        warn!(key = %query.key_expr(), "could not send reply: {e}");
                    }
                });
            }
        });
        Ok(Service { task })
    }
}

/// Sends the handler's reply, or its error as an error reply.
async fn answer<Rep: Message>(
    query: &Query,
    sender: Sender,
    result: Result<Rep, ServiceError>,
) -> Result<(), String> {
    match result {
        Ok(reply) => {
            let bytes = codec::encode(&Envelope::new(sender, reply)).map_err(|e| e.to_string())?;
            query
                .reply(query.key_expr().clone(), bytes)
                .await
                .map_err(|e| e.to_string())
        }
        Err(error) => {
            let bytes = codec::encode(&Envelope::new(sender, error)).map_err(|e| e.to_string())?;
            query.reply_err(bytes).await.map_err(|e| e.to_string())
        }
    }
}

/// Payloads up to this size are decoded on the async worker; larger ones (a long history)
/// on a blocking thread.
const INLINE_DECODE_BYTES: usize = 64 * 1024;

/// A served request: its size checked before anything is read, then decoded, then its field
/// limits checked. Every refusal is a `BadRequest` that says the limit and what came.
async fn read_request<Req: Message + Send + 'static>(
    payload: Option<&zenoh::bytes::ZBytes>,
) -> Result<Envelope<Req>, ServiceError> {
    let bad = |message: String| ServiceError::new(ErrorCode::BadRequest, message);
    let Some(payload) = payload else {
        return Err(bad(format!("a {} query needs a payload", Req::KIND)));
    };
    limits::check_size(Req::KIND, payload.len()).map_err(|e| bad(e.to_string()))?;
    let bytes = payload.to_bytes().into_owned();
    let decoded = if bytes.len() <= INLINE_DECODE_BYTES {
        codec::decode::<Req>(&bytes)
    } else {
        tokio::task::spawn_blocking(move || codec::decode::<Req>(&bytes))
            .await
            .map_err(|e| ServiceError::new(ErrorCode::Internal, format!("decoding stopped: {e}")))?
    };
    let request = decoded.map_err(|e| bad(e.to_string()))?;
    request
        .body
        .check_fields()
        .map_err(|e| bad(e.to_string()))?;
    Ok(request)
}

/// A running queryable; dropping it stops serving.
#[derive(Debug)]
pub struct Service {
    task: tokio::task::JoinHandle<()>,
}

impl Drop for Service {
    fn drop(&mut self) {
        self.task.abort();
    }
}
