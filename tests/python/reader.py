"""A bus reader in Python: proves the wire format is language-neutral.

Connects to a Zenoh router, subscribes to a key expression, decodes every payload as a
MessagePack map by field name, and prints one JSON line per message:
{"key": ..., "kind": ..., "sender": ..., "body": ..., "checks": {...}}.
`checks` holds a few fields read by name per kind, so the test sees Python reading them.
Binary fields become {"bytes": N}, as the Rust monitor shows them.

usage: reader.py ENDPOINT KEYEXPR COUNT
"""

import json
import sys
import threading

import msgpack
import zenoh


def jsonable(value):
    if isinstance(value, bytes):
        return {"bytes": len(value)}
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list):
        return [jsonable(v) for v in value]
    return value


def checks(kind, body):
    """Fields read by name, per kind."""
    if kind == "task.step":
        return {"action": body["action"]["action"], "x": body["action"]["coordinate"]["x"]}
    if kind == "device.frame":
        return {"width": body["meta"]["width"], "png_magic": body["bytes"][1:4].decode()}
    if kind == "task.request":
        return {"instruction": body["instruction"], "theta": body["options"]["theta"]}
    if kind == "device.info":
        return {"model": body["model"], "screen_width": body["screen"]["width"]}
    if kind == "reflect.record":
        return {"verdict": body["outcome"]["verdict"], "level": body["level"]}
    if kind == "task.status.reply":
        status = body["status"]
        return {"state": status["state"], "outcome": status["result"]["outcome"]}
    return {"fields": sorted(body.keys())}


def main():
    endpoint, keyexpr, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    done = threading.Event()
    seen = [0]

    def on_sample(sample):
        envelope = msgpack.unpackb(sample.payload.to_bytes(), raw=False)
        if envelope["schema"]["major"] != 1:
            print(json.dumps({"error": "unknown major version"}), flush=True)
            return
        kind = envelope["kind"]
        body = envelope["body"]
        line = {
            "key": str(sample.key_expr),
            "kind": kind,
            "sender": envelope["sender"],
            "sent_at_ms": envelope["sent_at_ms"],
            "body": jsonable(body),
            "checks": checks(kind, body),
        }
        print(json.dumps(line, ensure_ascii=False), flush=True)
        seen[0] += 1
        if seen[0] >= count:
            done.set()

    with zenoh.open(conf) as session:
        session.declare_subscriber(keyexpr, on_sample)
        print("ready", flush=True)
        if not done.wait(timeout=60):
            print(json.dumps({"error": f"timed out after {seen[0]} of {count}"}), flush=True)
            sys.exit(1)


if __name__ == "__main__":
    main()
