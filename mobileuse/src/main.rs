use clap::Parser;

#[tokio::main(flavor = "multi_thread")]
async fn main() -> std::process::ExitCode {
    mobileuse_runtime::memory::keep_freed_buffers();
    let cli = mobileuse::Cli::parse();
    mobileuse_runtime::telemetry::init_verbose(cli.common.log_json, cli.verbose);
    match mobileuse::run(cli).await {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", mobileuse::error_text(&e));
            std::process::ExitCode::FAILURE
        }
    }
}
