//! `mobileuse models check`: does this model server, with this family, give usable actions?
//! One screenshot (the simulated phone's home screen, or `--image`) with the family's
//! operator prompt, one call, and what the reply became: the action in the model's space,
//! the same on the device's screen, the confidence. When the reply does not parse in the
//! chosen family, every other family is tried on it and the one that fits is named.

use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context};
use mobileuse_model::{
    operator_messages, parse_completion, ChatReply, CoordinateContract, ImageData, ModelArgs,
    ModelClient, ModelFamily, OperatorInputs, ParsedAction, DEFAULT_TIPS, HOW_TO_CONFIGURE,
};
use mobileuse_protocol::Size;

#[derive(Debug, clap::Args)]
pub struct ModelsArgs {
    #[command(subcommand)]
    pub command: ModelsCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum ModelsCommand {
    /// Send one screenshot with the family's prompt and print what the reply parses to.
    Check(CheckArgs),
}

#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// A PNG screenshot to send instead of the simulated phone's home screen.
    #[arg(long)]
    pub image: Option<std::path::PathBuf>,
    /// The task the model is given.
    #[arg(long, default_value = "Open the Clock app")]
    pub task: String,
}

/// What one check found.
#[derive(Debug)]
pub struct CheckReport {
    pub family: ModelFamily,
    pub reply: ChatReply,
    pub parsed: Result<ParsedAction, String>,
    /// Families other than the chosen one whose parser reads the reply.
    pub fitting: Vec<ModelFamily>,
}

impl CheckReport {
    pub fn ok(&self) -> bool {
        self.parsed.is_ok()
    }
}

pub async fn run(args: ModelsArgs) -> anyhow::Result<bool> {
    match args.command {
        ModelsCommand::Check(args) => {
            let report = check(&args).await?;
            Ok(report.ok())
        }
    }
}

/// The screenshot to send and its size.
async fn screenshot(image: Option<&std::path::Path>) -> anyhow::Result<(Vec<u8>, Size, String)> {
    match image {
        Some(path) => {
            let bytes = tokio::fs::read(path)
                .await
                .with_context(|| format!("cannot read {}", path.display()))?;
            let size = png_size(&bytes).with_context(|| {
                format!("{} is not a PNG image (only PNG is read)", path.display())
            })?;
            Ok((bytes, size, path.display().to_string()))
        }
        None => {
            let png = tokio::task::spawn_blocking(|| -> anyhow::Result<Vec<u8>> {
                let config = simphone::PhoneConfig::default();
                let mut phone =
                    simphone::Phone::new(config, Arc::new(simphone::Faults::default()))?;
                Ok(phone.screencap_png()?.to_vec())
            })
            .await??;
            let size = png_size(&png).context("the simulated phone's frame")?;
            Ok((png, size, "the simulated phone's home screen".to_string()))
        }
    }
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(bytes: &[u8]) -> Option<Size> {
    let signature = b"\x89PNG\r\n\x1a\n";
    if bytes.len() < 24 || &bytes[..8] != signature || &bytes[12..16] != b"IHDR" {
        return None;
    }
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    Some(Size {
        width: be(&bytes[16..20]),
        height: be(&bytes[20..24]),
    })
}

/// One operator call as a task's first step would make it: the family's operator prompt and
/// system prompt, the screenshot, and for function calling the `tools`; no re-ask.
pub async fn ask_once(
    client: &ModelClient,
    contract: &CoordinateContract,
    instruction: &str,
    png: Vec<u8>,
) -> anyhow::Result<ChatReply> {
    let inputs = OperatorInputs {
        instruction: instruction.to_string(),
        tips: DEFAULT_TIPS.to_string(),
        ..OperatorInputs::default()
    };
    let messages = operator_messages(&inputs, contract, ImageData::png(png))?;
    let tools = contract.family.request_tools(contract);
    Ok(client.chat_with_tools(&messages, tools.as_ref()).await?)
}

/// Runs the check and prints it; an error only when nothing could be asked (no model, the
/// server unreachable).
pub async fn check(args: &CheckArgs) -> anyhow::Result<CheckReport> {
    let Some(config) = args.model.resolve(None) else {
        bail!(
            "{}",
            HOW_TO_CONFIGURE.replace("[ROLE.model] table of the --config file", "flags")
        );
    };
    let (family, picked) = config.family.resolve(&config.model);
    println!("server      {} (model {})", config.base_url, config.model);
    match picked {
        Some(why) => println!("family      {family} ({why})"),
        None => println!("family      {family} (--model-family)"),
    }
    let client = ModelClient::new(config)?;
    let (png, screen, what) = screenshot(args.image.as_deref()).await?;
    let contract = CoordinateContract::new(family, screen)?;
    println!(
        "screenshot  {what}, {}x{}; the model sees {} ({})",
        screen.width,
        screen.height,
        contract.resolution(),
        contract.coordinate_rule()
    );
    println!("task        {}", args.task);
    let started = Instant::now();
    let reply = ask_once(&client, &contract, &args.task, png)
        .await
        .context("the model call failed")?;
    println!(
        "reply       {:.1} s, {} tokens out, finish_reason {}:",
        started.elapsed().as_secs_f64(),
        reply.usage.completion_tokens,
        reply.finish_reason.as_deref().unwrap_or("(none)")
    );
    for line in reply.text.lines() {
        println!("  | {line}");
    }
    let parsed = parse_completion(&reply, &contract);
    let fitting = match &parsed {
        Ok(p) => {
            print_parsed(p, &contract, &reply);
            Vec::new()
        }
        Err(e) => {
            println!("FAIL        the reply does not parse as {family}: {e}");
            let fitting = other_fits(&reply, family, screen);
            match fitting.first() {
                Some(other) => {
                    println!("            it parses as {other}: try --model-family {other}")
                }
                None => println!(
                    "            no family reads it; check that the server serves a GUI-agent \
                     model and that --model names it"
                ),
            }
            fitting
        }
    };
    Ok(CheckReport {
        family,
        parsed: parsed.map_err(|e| e.to_string()),
        reply,
        fitting,
    })
}

fn print_parsed(parsed: &ParsedAction, contract: &CoordinateContract, reply: &ChatReply) {
    let model = serde_json::to_string(&parsed.action_in_model_space).unwrap_or_default();
    let device = serde_json::to_string(&contract.to_device_action(&parsed.action_in_model_space))
        .unwrap_or_default();
    println!(
        "parsed      {model} in model space (written `{}`)",
        parsed.raw_action_type
    );
    println!(
        "mapped      {device} on the {}x{} screen",
        contract.screen.width, contract.screen.height
    );
    if !parsed.description.is_empty() {
        println!("described   {}", parsed.description);
    }
    match reply.confidence_of(parsed) {
        Some(c) => println!("confidence  {c:.3} (mean log-probability of the action's name)"),
        None => println!(
            "confidence  none (the server sent no log-probabilities: every step is reflected on)"
        ),
    }
    if !parsed.repairs.is_empty() {
        println!("repaired    {}", parsed.repairs.join("; "));
    }
    println!("OK          the reply parses as {}", contract.family);
}

/// The other families whose parser reads this reply.
fn other_fits(reply: &ChatReply, family: ModelFamily, screen: Size) -> Vec<ModelFamily> {
    ModelFamily::ALL
        .into_iter()
        .filter(|f| *f != family)
        .filter(|f| {
            CoordinateContract::new(*f, screen).is_ok_and(|c| parse_completion(reply, &c).is_ok())
        })
        .collect()
}
