//! `adkit`: the command-line tool. Thin: it parses arguments, reads and
//! writes files, and maps errors to exit codes (0 success, 1 analysis
//! failure, 2 bad input). Physics lives in the `adkit` crate, formatting in
//! `adkit-report`.

mod cli;
mod filter_cmd;
mod io;
mod mc;
mod measurements;
mod report;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("adkit: error: {e:#}");
            ExitCode::from(if io::is_input_error(&e) { 2 } else { 1 })
        }
    }
}
