//! The scripted server in-process and as the `mobileuse-scripted-model` binary, spoken to
//! with plain HTTP/1.1 over TCP.

use std::process::Stdio;

use mobileuse_test_support::{
    child_env, task_marker, within, Cursors, Exhausted, Script, ScriptEntry, ScriptedModel, TempDir,
};
use serde_json::{json, Value};
use tokio::io::{AsyncBufReadExt, AsyncReadExt, AsyncWriteExt, BufReader};
use tokio::net::TcpStream;

/// One HTTP/1.1 request with `Connection: close`; returns the status and the body.
async fn http(addr: &str, method: &str, path: &str, body: Option<&Value>) -> (u16, String) {
    let mut stream = TcpStream::connect(addr).await.unwrap();
    let body = body.map(|b| b.to_string()).unwrap_or_default();
    let request = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    stream.write_all(request.as_bytes()).await.unwrap();
    let mut response = String::new();
    stream.read_to_string(&mut response).await.unwrap();
    let status = response
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let body = response
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    (status, body)
}

fn chat_body(text: &str) -> Value {
    json!({
        "model": "m",
        "messages": [{"role": "user", "content": [{"type": "text", "text": text}]}],
        "logprobs": true,
        "top_logprobs": 1
    })
}

const REPLY: &str = "Thought: ok\nAction: Tap\n<tool_call>\n{\"name\": \"mobile_use\", \"arguments\": {\"action\": \"click\", \"coordinate\": [1, 2]}}\n</tool_call>";

#[tokio::test(flavor = "multi_thread")]
async fn answers_the_marked_role_with_logprobs_and_reports_usage() {
    let script = Script::for_role(
        "action_reflector",
        vec![ScriptEntry::reply(REPLY).with_action_logprob(-2.5)],
    );
    let server = within(30, "the step", ScriptedModel::start(script))
        .await
        .unwrap();
    let addr = server.addr().to_string();
    let (status, body) = within(
        30,
        "the step",
        http(
            &addr,
            "POST",
            "/v1/chat/completions",
            Some(&chat_body("Role: action_reflector\nCheck this.")),
        ),
    )
    .await;
    assert_eq!(status, 200, "{body}");
    let v: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(v["choices"][0]["message"]["content"], REPLY);
    let tokens = v["choices"][0]["logprobs"]["content"].as_array().unwrap();
    let joined: String = tokens
        .iter()
        .map(|t| t["token"].as_str().unwrap())
        .collect();
    assert_eq!(joined, REPLY);
    let low: Vec<&str> = tokens
        .iter()
        .filter(|t| t["logprob"] == -2.5)
        .map(|t| t["token"].as_str().unwrap())
        .collect();
    assert_eq!(low.concat().trim_matches(|c| c == '"' || c == ' '), "click");
    assert!(v["usage"]["prompt_tokens"].as_u64().unwrap() > 0);

    // Exhausted: a clear 410 naming the role.
    let (status, body) = within(
        30,
        "the step",
        http(
            &addr,
            "POST",
            "/v1/chat/completions",
            Some(&chat_body("Role: action_reflector\nAgain.")),
        ),
    )
    .await;
    assert_eq!(status, 410);
    assert!(body.contains("action_reflector"), "{body}");
    let report = server.report();
    assert_eq!(report["action_reflector"].used, vec![0]);
    assert_eq!(report["action_reflector"].remaining, 0);
    assert_eq!(server.requests().len(), 2);
}

#[tokio::test(flavor = "multi_thread")]
async fn repeat_last_keeps_answering() {
    let mut script = Script::for_role(
        "default",
        vec![ScriptEntry::reply("a"), ScriptEntry::reply("b")],
    );
    script.when_exhausted = Exhausted::RepeatLast;
    let server = within(30, "the step", ScriptedModel::start(script))
        .await
        .unwrap();
    let addr = server.addr().to_string();
    let mut texts = Vec::new();
    for _ in 0..3 {
        let (_, body) = within(
            30,
            "the step",
            http(&addr, "POST", "/v1/chat/completions", Some(&chat_body("x"))),
        )
        .await;
        texts.push(content(&body));
    }
    assert_eq!(texts, vec!["a", "b", "b"]);
}

/// The reply text of a chat completion body.
fn content(body: &str) -> String {
    let v: Value = serde_json::from_str(body).unwrap();
    v["choices"][0]["message"]["content"]
        .as_str()
        .unwrap_or_default()
        .to_string()
}

fn operator_prompt(instruction: &str) -> String {
    format!("Role: operator\n\n## The task\n\n{instruction}\n\n## Previous actions\n\n(none)")
}

#[tokio::test(flavor = "multi_thread")]
async fn per_task_cursors_give_each_task_the_script_from_its_start() {
    let mut script = Script::for_role(
        "operator",
        vec![ScriptEntry::reply("first"), ScriptEntry::reply("second")],
    );
    script.cursors = Cursors::PerTask;
    let server = within(30, "start", ScriptedModel::start(script))
        .await
        .unwrap();
    let addr = server.addr().to_string();
    let ask = |instruction: &'static str| {
        let addr = addr.clone();
        async move {
            let body = chat_body(&operator_prompt(instruction));
            let (status, text) = within(
                30,
                "a reply",
                http(&addr, "POST", "/v1/chat/completions", Some(&body)),
            )
            .await;
            (status, content(&text))
        }
    };
    // Two tasks interleaved: each gets first, then second, then runs out on its own.
    assert_eq!(ask("Task A").await, (200, "first".into()));
    assert_eq!(ask("Task B").await, (200, "first".into()));
    assert_eq!(ask("Task A").await, (200, "second".into()));
    assert_eq!(ask("Task B").await, (200, "second".into()));
    assert_eq!(ask("Task A").await.0, 410);
    assert_eq!(
        task_marker(&operator_prompt("Task A")).as_deref(),
        Some("Task A")
    );
    assert_eq!(task_marker("Role: operator\nno task here"), None);
    // The default shares one cursor between tasks.
    let shared = Script::for_role(
        "operator",
        vec![ScriptEntry::reply("first"), ScriptEntry::reply("second")],
    );
    let server = within(30, "start", ScriptedModel::start(shared))
        .await
        .unwrap();
    let addr = server.addr().to_string();
    let body = chat_body(&operator_prompt("Task A"));
    let _ = within(
        30,
        "a",
        http(&addr, "POST", "/v1/chat/completions", Some(&body)),
    )
    .await;
    let body = chat_body(&operator_prompt("Task B"));
    let (_, text) = within(
        30,
        "b",
        http(&addr, "POST", "/v1/chat/completions", Some(&body)),
    )
    .await;
    assert_eq!(content(&text), "second");
}

#[tokio::test(flavor = "multi_thread")]
async fn max_concurrent_serves_in_slots_and_records_the_wait() {
    // One slot, 300 ms per reply: three requests at once are answered one after another,
    // about 0, 300 and 600 ms after they came, and each request's wait is recorded.
    let mut script = Script::for_role("default", vec![ScriptEntry::reply("r").latency(300)]);
    script.when_exhausted = Exhausted::RepeatLast;
    script.max_concurrent = Some(1);
    let server = within(30, "start", ScriptedModel::start(script))
        .await
        .unwrap();
    let addr = server.addr().to_string();
    let began = std::time::Instant::now();
    let mut calls = tokio::task::JoinSet::new();
    for _ in 0..3 {
        let addr = addr.clone();
        calls.spawn(async move {
            let body = chat_body("x");
            let (status, _) = http(&addr, "POST", "/v1/chat/completions", Some(&body)).await;
            (status, began.elapsed())
        });
    }
    let mut done = within(30, "three replies", calls.join_all()).await;
    done.sort_by_key(|(_, at)| *at);
    assert!(done.iter().all(|(status, _)| *status == 200));
    let ms: Vec<u128> = done.iter().map(|(_, at)| at.as_millis()).collect();
    assert!(ms[0] >= 300 && ms[1] >= 600 && ms[2] >= 900, "{ms:?}");
    let mut queued: Vec<u64> = server.requests().iter().map(|r| r.queued_ms).collect();
    queued.sort_unstable();
    assert!(queued[0] < 150, "{queued:?}");
    assert!((250..450).contains(&queued[1]), "{queued:?}");
    assert!((550..750).contains(&queued[2]), "{queued:?}");
    // Without a limit, the same three overlap and nobody waits.
    let mut script = Script::for_role("default", vec![ScriptEntry::reply("r").latency(300)]);
    script.when_exhausted = Exhausted::RepeatLast;
    let server = within(30, "start", ScriptedModel::start(script))
        .await
        .unwrap();
    let addr = server.addr().to_string();
    let began = std::time::Instant::now();
    let mut calls = tokio::task::JoinSet::new();
    for _ in 0..3 {
        let addr = addr.clone();
        calls.spawn(async move {
            let body = chat_body("x");
            http(&addr, "POST", "/v1/chat/completions", Some(&body)).await
        });
    }
    within(30, "three replies", calls.join_all()).await;
    assert!(began.elapsed().as_millis() < 850, "{:?}", began.elapsed());
    assert!(server.requests().iter().all(|r| r.queued_ms == 0));
    let zero = Script {
        max_concurrent: Some(0),
        ..Script::default()
    };
    assert!(zero.validate().is_err());
}

#[test]
fn a_bad_entry_is_refused() {
    let mut entry = ScriptEntry::reply("x");
    entry.hang = true;
    assert!(Script::for_role("operator", vec![entry])
        .validate()
        .is_err());
}

#[tokio::test(flavor = "multi_thread")]
async fn the_binary_serves_a_script_file() {
    let dir = std::env::temp_dir().join(format!("scripted-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("script.json");
    let script = json!({
        "roles": {"operator": [{"reply": REPLY, "logprobs": "none"}]},
        "models": ["m"]
    });
    std::fs::write(&path, script.to_string()).unwrap();
    let home = TempDir::new("scripted-model");
    let mut child = tokio::process::Command::new(env!("CARGO_BIN_EXE_mobileuse-scripted-model"))
        .env_clear()
        .envs(child_env(home.path()))
        .arg("--script")
        .arg(&path)
        .arg("--listen")
        .arg("127.0.0.1:0")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .kill_on_drop(true)
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut lines = BufReader::new(stdout).lines();
    let addr = within(30, "the step", lines.next_line())
        .await
        .unwrap()
        .unwrap();
    assert!(addr.starts_with("127.0.0.1:"), "{addr}");

    let (status, body) = within(30, "the step", http(&addr, "GET", "/v1/models", None)).await;
    assert_eq!(status, 200);
    assert!(body.contains("\"m\""), "{body}");
    let (status, body) = within(
        30,
        "the step",
        http(
            &addr,
            "POST",
            "/v1/chat/completions",
            Some(&chat_body("Role: operator\ngo")),
        ),
    )
    .await;
    assert_eq!(status, 200, "{body}");
    let v: Value = serde_json::from_str(&body).unwrap();
    assert!(v["choices"][0]["logprobs"].is_null());
    let (status, body) = within(
        30,
        "the step",
        http(&addr, "GET", "/scripted/requests", None),
    )
    .await;
    assert_eq!(status, 200);
    let recorded: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(recorded[0]["role"], "operator");
    assert_eq!(recorded[0]["entry"], 0);

    child.start_kill().unwrap();
    within(30, "the step", child.wait()).await.unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}
