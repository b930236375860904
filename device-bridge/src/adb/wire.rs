//! The smart-socket framing of the adb server: a request is its length as four hex digits
//! followed by the text; the reply starts with `OKAY` or `FAIL`, and `FAIL` (like most
//! host-service replies) carries a length-prefixed string.

use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};

use super::AdbError;

/// The longest request the adb server accepts (its length must fit in four hex digits).
pub const MAX_REQUEST_LEN: usize = 0xffff;

/// `0012host:version` for `host:version`.
pub fn frame_request(request: &str) -> Result<Vec<u8>, AdbError> {
    if request.len() > MAX_REQUEST_LEN {
        return Err(AdbError::Protocol {
            what: truncate(request),
            detail: format!(
                "request is {} bytes; the adb protocol allows at most {MAX_REQUEST_LEN}",
                request.len()
            ),
        });
    }
    let mut bytes = format!("{:04x}", request.len()).into_bytes();
    bytes.extend_from_slice(request.as_bytes());
    Ok(bytes)
}

/// A request shortened for error messages.
pub fn truncate(request: &str) -> String {
    const MAX: usize = 120;
    if request.len() <= MAX {
        return request.to_owned();
    }
    let cut = (0..=MAX)
        .rev()
        .find(|i| request.is_char_boundary(*i))
        .unwrap_or(0);
    format!("{}…", &request[..cut])
}

fn io_error(what: &str, source: std::io::Error) -> AdbError {
    AdbError::Io {
        what: truncate(what),
        source,
    }
}

/// Sends one request and reads the status; `FAIL` becomes [`AdbError::Refused`].
pub async fn send_request<S>(stream: &mut S, request: &str) -> Result<(), AdbError>
where
    S: AsyncRead + AsyncWrite + Unpin,
{
    let bytes = frame_request(request)?;
    stream
        .write_all(&bytes)
        .await
        .map_err(|e| io_error(request, e))?;
    read_status(stream, request).await
}

/// Reads the four bytes every reply starts with: a status or a hex length.
async fn read_four<S>(stream: &mut S, what: &str) -> Result<[u8; 4], AdbError>
where
    S: AsyncRead + Unpin,
{
    let mut four = [0u8; 4];
    stream
        .read_exact(&mut four)
        .await
        .map_err(|e| io_error(what, e))?;
    Ok(four)
}

/// Reads `OKAY` or `FAIL` + message.
pub async fn read_status<S>(stream: &mut S, request: &str) -> Result<(), AdbError>
where
    S: AsyncRead + Unpin,
{
    match &read_four(stream, request).await? {
        b"OKAY" => Ok(()),
        b"FAIL" => {
            let message = read_string(stream, request).await?;
            Err(AdbError::Refused {
                request: truncate(request),
                message,
            })
        }
        other => Err(AdbError::Protocol {
            what: truncate(request),
            detail: format!(
                "expected OKAY or FAIL, got {:?}",
                String::from_utf8_lossy(other)
            ),
        }),
    }
}

/// Reads four hex digits of length and that many bytes.
pub async fn read_block<S>(stream: &mut S, what: &str) -> Result<Vec<u8>, AdbError>
where
    S: AsyncRead + Unpin,
{
    let len = read_four(stream, what).await?;
    let len = std::str::from_utf8(&len)
        .ok()
        .and_then(|s| usize::from_str_radix(s, 16).ok())
        .ok_or_else(|| AdbError::Protocol {
            what: truncate(what),
            detail: format!("bad length prefix {:?}", String::from_utf8_lossy(&len)),
        })?;
    let mut body = vec![0u8; len];
    stream
        .read_exact(&mut body)
        .await
        .map_err(|e| io_error(what, e))?;
    Ok(body)
}

/// [`read_block`] as text.
pub async fn read_string<S>(stream: &mut S, what: &str) -> Result<String, AdbError>
where
    S: AsyncRead + Unpin,
{
    let body = read_block(stream, what).await?;
    Ok(String::from_utf8_lossy(&body).into_owned())
}

/// Everything until the other side closes.
/// The largest buffer [`read_to_end`] makes ahead (a 4K screen's raw capture is 33 MB).
const MAX_EXPECTED: usize = 64 << 20;

/// Everything until the stream ends, into a buffer made for `expected` bytes at first (a
/// screenshot's size: no growing and copying a 10 MB buffer as it fills).
pub async fn read_to_end<S>(
    stream: &mut S,
    what: &str,
    expected: usize,
) -> Result<Vec<u8>, AdbError>
where
    S: AsyncRead + Unpin,
{
    let mut out = Vec::with_capacity(expected.min(MAX_EXPECTED));
    stream
        .read_to_end(&mut out)
        .await
        .map_err(|e| io_error(what, e))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_length_prefixed_in_hex() {
        assert_eq!(frame_request("host:version").unwrap(), b"000chost:version");
        assert_eq!(
            frame_request("host:transport:127.0.0.1:40001").unwrap(),
            b"001ehost:transport:127.0.0.1:40001"
        );
        assert!(frame_request(&"x".repeat(MAX_REQUEST_LEN + 1)).is_err());
    }

    #[tokio::test]
    async fn fail_carries_the_servers_message() {
        let mut reply: &[u8] = b"FAIL0010device not found";
        let mut both = tokio::io::join(&mut reply, tokio::io::sink());
        let err = send_request(&mut both, "host:transport:x")
            .await
            .unwrap_err();
        match err {
            AdbError::Refused { message, .. } => assert_eq!(message, "device not found"),
            other => panic!("{other:?}"),
        }
        let mut reply: &[u8] = b"OKAY00040029";
        let mut both = tokio::io::join(&mut reply, tokio::io::sink());
        send_request(&mut both, "host:version").await.unwrap();
        assert_eq!(read_string(&mut both, "v").await.unwrap(), "0029");
    }
}
