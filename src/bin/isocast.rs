//! The `isocast` binary (feature `cli`): logging, then `isocast::cli`: render, info, devices, accuracy, bench.

use std::process::ExitCode;

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = match isocast::cli::parse() {
        Ok(cli) => cli,
        Err(message) => {
            eprintln!("error: {message}");
            return ExitCode::FAILURE;
        }
    };
    match isocast::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of stdout went away (`isocast info FILE | head`): stop quietly.
        Err(e) if isocast::cli::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", isocast::cli::error_line(&e));
            ExitCode::FAILURE
        }
    }
}
