//! `leanbake`: parse, dispatch, print, exit. The work lives in the `leanbake` library.

mod cli;
mod run;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match run::run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("error[{}]: {e}", e.code());
            ExitCode::from(if matches!(e, lean_core::Error::Parameter(_)) {
                2
            } else {
                1
            })
        }
    }
}
