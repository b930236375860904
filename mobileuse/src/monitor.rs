//! `mobileuse monitor [KEYEXPR] [--json]`: every message on the bus, decoded.

use std::io::Write;

use mobileuse_protocol::{Bus, BusEvent};
use mobileuse_runtime::shutdown::Shutdown;

#[derive(Debug, clap::Args)]
pub struct MonitorArgs {
    /// Key expression to watch [default: everything under the bus root].
    pub key: Option<String>,
    /// One JSON object per line (`key`, `kind`, `sender`, `sent_at_ms`, `body`).
    #[arg(long)]
    pub json: bool,
    /// Stop after this many events.
    #[arg(long)]
    pub count: Option<u64>,
}

pub async fn run(bus: &Bus, args: MonitorArgs, shutdown: Shutdown) -> anyhow::Result<()> {
    let key = args.key.unwrap_or_else(|| bus.keys().everything());
    let watch = bus.watch(&key).await?;
    eprintln!("watching {key} (Ctrl-C to stop)");
    let mut seen = 0u64;
    let stdout = std::io::stdout();
    loop {
        let event = tokio::select! {
            event = watch.recv() => event,
            () = shutdown.wait() => None,
        };
        let Some(event) = event else { break };
        let line = if args.json {
            json_line(&event)
        } else {
            human_line(&event)
        };
        let mut out = stdout.lock();
        if writeln!(out, "{line}").and_then(|()| out.flush()).is_err() {
            break; // stdout closed (e.g. piped into `head`)
        }
        seen += 1;
        if args.count.is_some_and(|n| seen >= n) {
            break;
        }
    }
    Ok(())
}

/// One JSON object: the key and either the decoded envelope, a liveliness change, or the
/// decode error.
pub fn json_line(event: &BusEvent) -> String {
    let value = match event {
        BusEvent::Message {
            key,
            message: Ok(env),
        } => serde_json::json!({
            "key": key,
            "kind": env.kind,
            "schema": env.schema,
            "sender": env.sender,
            "sent_at_ms": env.sent_at_ms,
            "trace": env.trace,
            "body": env.body,
        }),
        BusEvent::Message {
            key,
            message: Err(e),
        } => {
            serde_json::json!({ "key": key, "error": e.to_string() })
        }
        BusEvent::Alive { key } => serde_json::json!({ "key": key, "liveliness": "alive" }),
        BusEvent::Gone { key } => serde_json::json!({ "key": key, "liveliness": "gone" }),
    };
    value.to_string()
}

/// A line for people: key, kind, sender, then the body in compact JSON (cut when long).
pub fn human_line(event: &BusEvent) -> String {
    const MAX_BODY: usize = 400;
    match event {
        BusEvent::Message {
            key,
            message: Ok(env),
        } => {
            let mut body = env.body.to_string();
            if body.len() > MAX_BODY {
                let cut = (0..=MAX_BODY)
                    .rev()
                    .find(|i| body.is_char_boundary(*i))
                    .unwrap_or(0);
                body.truncate(cut);
                body.push_str(" …");
            }
            format!(
                "{key}  {kind} from {role}/{instance}  {body}",
                kind = env.kind,
                role = env.sender.role,
                instance = env.sender.instance,
            )
        }
        BusEvent::Message {
            key,
            message: Err(e),
        } => format!("{key}  UNREADABLE: {e}"),
        BusEvent::Alive { key } => format!("{key}  ALIVE"),
        BusEvent::Gone { key } => format!("{key}  GONE"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mobileuse_protocol::{decode_dynamic, samples};

    fn event(kind: &str) -> BusEvent {
        let sample = samples::all().into_iter().find(|s| s.kind == kind).unwrap();
        BusEvent::Message {
            key: sample.key.clone(),
            message: decode_dynamic(&sample.bytes),
        }
    }

    #[test]
    fn json_lines_carry_key_kind_and_named_fields() {
        let line: serde_json::Value =
            serde_json::from_str(&json_line(&event("task.step"))).unwrap();
        assert_eq!(line["key"], "mobileuse/task/task-golden/step/3");
        assert_eq!(line["kind"], "task.step");
        assert_eq!(line["sender"]["role"], "operator");
        assert_eq!(line["body"]["action"]["action"], "click");
    }

    #[test]
    fn human_lines_are_one_line_and_cut_long_bodies() {
        let line = human_line(&event("device.frame"));
        assert!(line.starts_with("mobileuse/device/127.0.0.1:6520/frame/frame-8  device.frame from device-bridge/golden-1"));
        assert!(!line.contains('\n'));
        let long = human_line(&event("reflect.global.request"));
        assert!(long.len() < 700, "cut: {}", long.len());
        let gone = human_line(&BusEvent::Gone {
            key: "mobileuse/alive/operator/op-1".into(),
        });
        assert_eq!(gone, "mobileuse/alive/operator/op-1  GONE");
        let bad = human_line(&BusEvent::Message {
            key: "k".into(),
            message: decode_dynamic(b"\x01"),
        });
        assert!(bad.starts_with("k  UNREADABLE: "));
    }
}
