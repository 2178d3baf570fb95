//! `leanbake`: parse, dispatch, print, exit. The work lives in the `leanbake` library.

mod cli;
mod run;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // `--json` anywhere asks for a JSON error object on stdout too, parse errors included.
    let json = std::env::args_os().any(|a| a == "--json");
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => {
            if json {
                print_json_error("parameter", &e.kind().to_string(), 2);
            }
            e.exit() // clap prints its message; usage errors exit 2
        }
        Err(e) => e.exit(), // --help, --version
    };
    match run::run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("error[{}]: {}", e.code(), cli::describe(&e));
            let code = if matches!(
                e,
                lean_core::Error::Parameter(_) | lean_core::Error::Invalid { .. }
            ) {
                2
            } else {
                1
            };
            if json {
                print_json_error(e.code(), &cli::describe(&e), code);
            }
            ExitCode::from(code)
        }
    }
}

/// The `--json` form of an error that stops the command before any file is processed.
fn print_json_error(code: &'static str, message: &str, exit_code: u8) {
    leanbake::report::print(&leanbake::report::StopReport {
        version: leanbake::report::VERSION,
        ok: false,
        exit_code,
        error: leanbake::report::ErrorEntry {
            code,
            file: None,
            message: message.to_string(),
        },
    });
}
