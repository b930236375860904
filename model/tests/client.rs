//! The model client against the scripted server over real HTTP: what is sent, retries,
//! timeouts, errors, re-asking, and confidence from log-probabilities.

use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use mobileuse_model::{
    ask_action, history_line, operator_messages, ActionReply, ApiKey, ChatMessage,
    CoordinateContract, ImageData, ImageEncoding, ModelClient, ModelConfig, ModelError,
    ModelFamily, OperatorInputs,
};
use mobileuse_protocol::messages::{Action, Point, Size, SystemButton};
use mobileuse_test_support::{within, LogprobSpec, Script, ScriptEntry, ScriptedModel};

const CLICK_REPLY: &str = "Thought: The Notes app is on the home screen; I should click it.\nAction: Tap the Notes icon\n<tool_call>\n{\"name\": \"mobile_use\", \"arguments\": {\"action\": \"click\", \"coordinate\": [546, 1204]}}\n</tool_call>";

/// The scripted model serving `script` (started within 30 s).
async fn start(script: Script) -> ScriptedModel {
    within(30, "the scripted model", ScriptedModel::start(script))
        .await
        .unwrap()
}

fn config(server: &ScriptedModel) -> ModelConfig {
    let mut config = ModelConfig::new(server.base_url(), "qwen2.5-vl-test");
    config.backoff_ms = 10;
    config.timeout_ms = 5_000;
    config.max_retries = 3;
    // The tests' screenshot is a stub of PNG bytes: sent as it is.
    config.image = ImageEncoding::Png;
    config
}

fn screen() -> Size {
    Size {
        width: 1080,
        height: 2400,
    }
}

fn png() -> ImageData {
    ImageData::png(vec![0x89, b'P', b'N', b'G', 1, 2, 3])
}

/// The operator's call (Qwen2.5-VL, two re-asks) against a scripted model answering with
/// `entries`; the server is returned for what it recorded.
async fn ask_operator(
    entries: Vec<ScriptEntry>,
) -> (ScriptedModel, Result<ActionReply, ModelError>) {
    let script = Script::for_role("operator", entries);
    let server = start(script).await;
    let client = ModelClient::new(config(&server)).unwrap();
    let contract = CoordinateContract::new(ModelFamily::Qwen25Vl, screen()).unwrap();
    let request = operator_request(&contract);
    let reply = within(30, "the step", ask_action(&client, request, &contract, 2)).await;
    (server, reply)
}

fn operator_request(contract: &CoordinateContract) -> Vec<ChatMessage> {
    let inputs = OperatorInputs {
        instruction: "Create a note called Groceries".to_string(),
        history: history_line(
            1,
            "Open Notes",
            &Action::Open {
                text: "Notes".to_string(),
            },
            contract,
        ),
        feedback: "The app opened.".to_string(),
        progress: "Notes is open.".to_string(),
        ..OperatorInputs::default()
    };
    operator_messages(&inputs, contract, png()).unwrap()
}

#[tokio::test(flavor = "multi_thread")]
async fn the_request_carries_model_temperature_logprobs_image_key_and_prompt() {
    let server = start(Script::for_role(
        "operator",
        vec![ScriptEntry::reply(CLICK_REPLY)],
    ))
    .await;
    let mut config = config(&server);
    config.api_key = Some(ApiKey::new("sk-test-key"));
    let client = ModelClient::new(config).unwrap();
    let contract = CoordinateContract::new(ModelFamily::Qwen25Vl, screen()).unwrap();
    let reply = within(
        30,
        "the step",
        ask_action(&client, operator_request(&contract), &contract, 2),
    )
    .await
    .unwrap();
    assert_eq!(
        reply.action,
        Action::Click {
            coordinate: Point { x: 540, y: 1200 }
        }
    );
    assert_eq!(reply.parsed.description, "Tap the Notes icon");

    let requests = server.requests_for("operator");
    assert_eq!(requests.len(), 1);
    let sent = &requests[0];
    assert_eq!(sent.model(), Some("qwen2.5-vl-test"));
    assert_eq!(sent.body["temperature"], 0.0);
    assert_eq!(sent.body["logprobs"], true);
    assert_eq!(sent.body["top_logprobs"], 1);
    assert_eq!(sent.body["stream"], false);
    assert_eq!(sent.authorization.as_deref(), Some("Bearer sk-test-key"));
    let images = sent.image_urls();
    assert_eq!(images.len(), 1);
    assert!(
        images[0].starts_with("data:image/png;base64,iVBORw"),
        "{}",
        images[0]
    );
    let text = sent.all_text();
    assert!(
        text.contains("1092x2408"),
        "the resized resolution is stated"
    );
    assert!(text.contains("Create a note called Groceries"));
    assert!(text.contains("Step 1: Open Notes"), "history is included");
    assert!(text.contains("The app opened."), "feedback is included");
    assert!(text.contains("Notes is open."), "progress is included");
    assert!(
        !text.contains("{instruction}"),
        "every placeholder was filled"
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn retries_429_with_retry_after_and_500_then_succeeds() {
    let server = start(Script::for_role(
        "default",
        vec![
            ScriptEntry::http_error(429).retry_after(1),
            ScriptEntry::http_error(500),
            ScriptEntry::reply("hello"),
        ],
    ))
    .await;
    let client = ModelClient::new(config(&server)).unwrap();
    let started = Instant::now();
    let reply = within(30, "the step", client.chat(&[ChatMessage::user("hi")]))
        .await
        .unwrap();
    assert_eq!(reply.text, "hello");
    assert_eq!(reply.attempts, 3);
    assert!(
        started.elapsed() >= Duration::from_millis(950),
        "Retry-After: 1 was honoured ({:?})",
        started.elapsed()
    );
    assert_eq!(server.report()["default"].used, vec![0, 1, 2]);
}

#[tokio::test(flavor = "multi_thread")]
async fn gives_up_after_max_retries_with_the_status() {
    let server = start(Script::for_role(
        "default",
        vec![ScriptEntry::http_error(503); 4],
    ))
    .await;
    let mut config = config(&server);
    config.max_retries = 2;
    let client = ModelClient::new(config).unwrap();
    let err = within(30, "the step", client.chat(&[ChatMessage::user("hi")]))
        .await
        .unwrap_err();
    assert!(
        matches!(
            err,
            ModelError::Http {
                status: 503,
                attempts: 3,
                ..
            }
        ),
        "{err:?}"
    );
    assert_eq!(server.requests().len(), 3);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_hang_times_out_and_the_retry_succeeds() {
    let server = start(Script::for_role(
        "default",
        vec![ScriptEntry::hang(), ScriptEntry::reply("after the hang")],
    ))
    .await;
    let mut config = config(&server);
    config.timeout_ms = 300;
    let client = ModelClient::new(config).unwrap();
    let reply = within(30, "the step", client.chat(&[ChatMessage::user("hi")]))
        .await
        .unwrap();
    assert_eq!(reply.text, "after the hang");
    assert_eq!(reply.attempts, 2);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_hang_every_time_is_a_timeout_error() {
    let server = start(Script::for_role("default", vec![ScriptEntry::hang(); 2])).await;
    let mut config = config(&server);
    config.timeout_ms = 200;
    config.max_retries = 1;
    let client = ModelClient::new(config).unwrap();
    let err = within(30, "the step", client.chat(&[ChatMessage::user("hi")]))
        .await
        .unwrap_err();
    assert!(
        matches!(err, ModelError::Timeout { attempts: 2, .. }),
        "{err:?}"
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn unauthorized_says_to_check_the_api_key_and_is_not_retried() {
    let mut script = Script::for_role("default", vec![ScriptEntry::reply("never")]);
    script.api_key = Some("right-key".to_string());
    let server = start(script).await;
    let mut config = config(&server);
    config.api_key = Some(ApiKey::new("wrong-key"));
    let client = ModelClient::new(config).unwrap();
    let err = within(30, "the step", client.chat(&[ChatMessage::user("hi")]))
        .await
        .unwrap_err();
    assert!(matches!(err, ModelError::Unauthorized { .. }), "{err:?}");
    assert!(err.to_string().contains("MOBILEUSE_API_KEY"), "{err}");
    assert!(!err.to_string().contains("wrong-key"));
    assert_eq!(server.requests().len(), 1);
}

#[tokio::test(flavor = "multi_thread")]
async fn an_unknown_model_names_the_model_and_the_url() {
    let mut script = Script::for_role("default", vec![ScriptEntry::reply("never")]);
    script.models = vec!["served-model".to_string()];
    let server = start(script).await;
    let client = ModelClient::new(config(&server)).unwrap();
    let err = within(30, "the step", client.chat(&[ChatMessage::user("hi")]))
        .await
        .unwrap_err();
    let message = err.to_string();
    assert!(matches!(err, ModelError::ModelNotFound { .. }), "{err:?}");
    assert!(
        message.contains("model `qwen2.5-vl-test` not served at"),
        "{message}"
    );
    assert!(message.contains(&server.base_url()), "{message}");
}

#[tokio::test(flavor = "multi_thread")]
async fn garbage_then_a_reply_without_tool_call_then_a_valid_one() {
    let (server, reply) = ask_operator(vec![
        ScriptEntry::garbage("<html>502 Bad Gateway</html>"),
        ScriptEntry::reply("Thought: I am not sure what to do.\nAction: think more"),
        ScriptEntry::reply(
            "Thought: Go back.\nAction: Press Back\n<tool_call>\n{\"name\": \"mobile_use\", \"arguments\": {\"action\": \"system_button\", \"button\": \"Back\"}}\n</tool_call>",
        ),
    ])
    .await;
    let reply = reply.unwrap();
    assert_eq!(
        reply.action,
        Action::SystemButton {
            button: SystemButton::Back
        }
    );
    // The non-JSON body was retried by the client; the reply without a tool call was
    // re-asked with the error.
    assert_eq!(reply.attempts, 2);
    assert_eq!(reply.usage.len(), 2);
    assert_eq!(reply.rejected.len(), 1);
    assert_eq!(reply.rejected[0].kind(), "no_tool_call");
    let requests = server.requests_for("operator");
    assert_eq!(requests.len(), 3);
    let reask = &requests[2];
    // Qwen families get the `<tools>` system prompt first, as the reference sends it.
    assert_eq!(
        reask.message_roles(),
        vec!["system", "user", "assistant", "user"]
    );
    assert!(reask.texts()[0].contains("<tools>"), "{:?}", reask.texts());
    let correction = reask.texts().last().cloned().unwrap_or_default();
    assert!(correction.contains("no <tool_call>"), "{correction}");
    assert!(
        correction.contains("\"name\": \"mobile_use\""),
        "{correction}"
    );
    assert_eq!(reask.image_urls().len(), 1, "the screenshot is still there");
}

#[tokio::test(flavor = "multi_thread")]
async fn replies_that_never_parse_end_in_an_error_not_an_action() {
    let (server, err) = ask_operator(vec![
        ScriptEntry::reply("I think the task is done."),
        ScriptEntry::reply("<tool_call>{\"action\": \"teleport\"}</tool_call>"),
        ScriptEntry::reply("<tool_call>{\"action\": \"terminate\"}</tool_call>"),
        ScriptEntry::reply(CLICK_REPLY),
    ])
    .await;
    let err = err.unwrap_err();
    match err {
        ModelError::Unparseable {
            attempts,
            last_error,
            calls,
            ..
        } => {
            assert_eq!(attempts, 3);
            assert_eq!(calls.len(), 3);
            assert!(
                calls[0].reply.contains("I think the task is done.") && !calls[0].prompt.is_empty()
            );
            assert_eq!(last_error.kind(), "missing_field");
        }
        other => panic!("expected Unparseable, got {other:?}"),
    }
    assert_eq!(server.report()["operator"].remaining, 1);
}

#[tokio::test(flavor = "multi_thread")]
async fn confidence_is_the_mean_logprob_of_the_action_type_tokens() {
    // Hand-split tokens: the thought also says "click" with a very low logprob, which
    // must not count; `click` in the tool call arrives as `"cl` + `ick",`.
    let tokens: Vec<(String, f64)> = [
        ("Thought", -0.01),
        (": I", -0.01),
        (" should", -0.01),
        (" click", -5.0),
        (" it", -0.01),
        (".\n", -0.01),
        ("Action", -0.01),
        (":", -0.01),
        (" Tap", -0.01),
        ("\n", -0.01),
        ("<tool_call>", -0.01),
        ("\n{\"", -0.01),
        ("name", -0.01),
        ("\":", -0.01),
        (" \"", -0.01),
        ("mobile", -0.01),
        ("_use", -0.01),
        ("\",", -0.01),
        (" \"", -0.01),
        ("arguments", -0.01),
        ("\":", -0.01),
        (" {\"", -0.01),
        ("action", -0.01),
        ("\":", -0.01),
        (" \"cl", -0.8),
        ("ick\",", -0.4),
        (" \"coordinate\": [546, 1204]}}", -0.01),
        ("\n</tool_call>", -0.01),
    ]
    .iter()
    .map(|(t, l)| (t.to_string(), *l))
    .collect();
    let text: String = tokens.iter().map(|(t, _)| t.as_str()).collect();
    let server = start(Script::for_role(
        "operator",
        vec![
            ScriptEntry::reply(text).with_logprobs(LogprobSpec::Tokens(tokens)),
            ScriptEntry::reply(CLICK_REPLY).with_action_logprob(-1.5),
        ],
    ))
    .await;
    let client = ModelClient::new(config(&server)).unwrap();
    let contract = CoordinateContract::new(ModelFamily::Qwen25Vl, screen()).unwrap();
    let first = within(
        30,
        "the step",
        ask_action(&client, operator_request(&contract), &contract, 0),
    )
    .await
    .unwrap();
    let c = first.confidence.unwrap();
    assert!((c - (-0.6)).abs() < 1e-9, "confidence {c}");
    let second = within(
        30,
        "the step",
        ask_action(&client, operator_request(&contract), &contract, 0),
    )
    .await
    .unwrap();
    let c = second.confidence.unwrap();
    assert!((c - (-1.5)).abs() < 1e-9, "confidence {c}");
}

#[derive(Clone, Default)]
struct Captured(Arc<Mutex<Vec<u8>>>);

impl Write for Captured {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn no_logprobs_gives_no_confidence_and_warns_once() {
    let captured = Captured::default();
    let writer = captured.clone();
    let subscriber = tracing_subscriber::fmt()
        .with_writer(move || writer.clone())
        .with_max_level(tracing::Level::WARN)
        .with_ansi(false)
        .finish();
    let _guard = tracing::subscriber::set_default(subscriber);

    let server = start(Script::for_role(
        "operator",
        vec![ScriptEntry::reply(CLICK_REPLY).without_logprobs(); 2],
    ))
    .await;
    let client = ModelClient::new(config(&server)).unwrap();
    let contract = CoordinateContract::new(ModelFamily::Qwen25Vl, screen()).unwrap();
    for _ in 0..2 {
        let reply = within(
            30,
            "the step",
            ask_action(&client, operator_request(&contract), &contract, 0),
        )
        .await
        .unwrap();
        assert_eq!(reply.confidence, None);
    }
    let logs = String::from_utf8(captured.0.lock().unwrap().clone()).unwrap();
    assert_eq!(
        logs.matches("no log-probabilities").count(),
        1,
        "warned exactly once: {logs}"
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn roles_are_recognised_by_marker_and_by_model_name() {
    let mut script = Script::for_role("progressor", vec![ScriptEntry::reply("Progress: one")])
        .with_role(
            "global_reflector",
            vec![ScriptEntry::reply("Verdict: done")],
        )
        .with_role("default", vec![ScriptEntry::reply("plain")]);
    script
        .model_roles
        .insert("judge-model".to_string(), "global_reflector".to_string());
    let server = start(script).await;
    let client = ModelClient::new(config(&server)).unwrap();
    let prompt = mobileuse_model::PromptRole::Progressor
        .render(&[
            ("instruction", "x"),
            ("previous_progress", "none"),
            ("history", "none"),
            ("current_step", "none"),
            ("reflections", "none"),
        ])
        .unwrap();
    let reply = within(30, "the step", client.chat(&[ChatMessage::user(prompt)]))
        .await
        .unwrap();
    assert_eq!(reply.text, "Progress: one");
    let mut judge = config(&server);
    judge.model = "judge-model".to_string();
    let judge = ModelClient::new(judge).unwrap();
    let reply = within(
        30,
        "the step",
        judge.chat(&[ChatMessage::user("is it done?")]),
    )
    .await
    .unwrap();
    assert_eq!(reply.text, "Verdict: done");
    let reply = within(30, "the step", client.chat(&[ChatMessage::user("hello")]))
        .await
        .unwrap();
    assert_eq!(reply.text, "plain");
    assert!(reply.usage.prompt_tokens > 0 && reply.usage.completion_tokens > 0);
}

/// A reply the token limit cut (`finish_reason: length`) is never executed, even when what
/// is left parses: the text to type may be cut too. The model is asked again and told why.
#[tokio::test(flavor = "multi_thread")]
async fn a_reply_cut_off_by_the_token_limit_is_asked_again_not_executed() {
    let cut = "Thought: Type the list.\nAction: Type the shopping list\n<tool_call>\n{\"name\": \"mobile_use\", \"arguments\": {\"action\": \"type\", \"text\": \"milk, eggs, bre\"}}\n</tool_call>";
    let (server, reply) = ask_operator(vec![
        ScriptEntry::reply(cut).cut_off(),
        ScriptEntry::reply(CLICK_REPLY),
    ])
    .await;
    let reply = reply.unwrap();
    assert_eq!(reply.attempts, 2);
    assert_eq!(reply.rejected[0].kind(), "cut_off");
    assert_eq!(
        reply.action.name(),
        "click",
        "the cut reply's text was never typed"
    );
    let reask = &server.requests_for("operator")[1];
    let correction = reask.texts().last().cloned().unwrap_or_default();
    assert!(correction.contains("cut off"), "{correction}");
}

/// A real screenshot (PNG) under the default `image = "jpeg:80"` reaches the server as a
/// JPEG of the same size; one that cannot be decoded is an error that names the setting,
/// and the server is not called.
#[tokio::test]
async fn images_are_sent_as_the_role_says() {
    let server = start(Script::for_role(
        "default",
        vec![ScriptEntry::reply(CLICK_REPLY)],
    ))
    .await;
    let mut config = config(&server);
    config.image = ImageEncoding::default();
    let client = ModelClient::new(config).unwrap();
    let screen =
        image::RgbaImage::from_fn(108, 240, |x, y| image::Rgba([x as u8, y as u8, 90, 255]));
    let mut encoded = std::io::Cursor::new(Vec::new());
    screen
        .write_to(&mut encoded, image::ImageFormat::Png)
        .unwrap();
    let message = ChatMessage::user_with_images("look", [ImageData::png(encoded.into_inner())]);
    within(30, "the call", client.chat(std::slice::from_ref(&message)))
        .await
        .unwrap();
    let sent = server.requests_for("default");
    let url = &sent[0].image_urls()[0];
    let b64 = url.strip_prefix("data:image/jpeg;base64,").expect("a JPEG");
    let bytes = base64::Engine::decode(&base64::engine::general_purpose::STANDARD, b64).unwrap();
    let shown = image::load_from_memory(&bytes).unwrap();
    assert_eq!((shown.width(), shown.height()), (108, 240));

    let broken = ChatMessage::user_with_images("look", [png()]);
    let err = within(30, "the call", client.chat(&[broken]))
        .await
        .unwrap_err();
    assert!(matches!(err, ModelError::Image(_)), "{err}");
    assert!(err.to_string().contains("image = \"png\""), "{err}");
    assert_eq!(
        server.requests_for("default").len(),
        1,
        "no call for a broken image"
    );
}
