//! `adkit`: the command-line tool. Thin: it parses arguments, reads and
//! writes files, and maps errors to exit codes (0 success, 1 analysis
//! failure, 2 bad input). Physics lives in the `adkit` crate, formatting in
//! `adkit-report`.

mod cli;
mod filter_cmd;
mod gyro_cmd;
mod io;
mod mc;
mod report;
mod sweep_cmd;

use std::process::ExitCode;

use clap::error::ErrorKind;
use clap::{CommandFactory, Parser};

fn main() -> ExitCode {
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(e) => return usage_error(&e),
    };
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!(
                "adkit: error: {}",
                adkit::message::one_line(&format!("{e:#}"))
            );
            ExitCode::from(if io::is_input_error(&e) { 2 } else { 1 })
        }
    }
}

/// `--help` and `--version` print as clap writes them (exit 0); a usage
/// error is one line, `adkit: error: ... (try 'adkit COMMAND --help')`,
/// exit 2.
fn usage_error(e: &clap::Error) -> ExitCode {
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
    }
    let args: Vec<String> = std::env::args().collect();
    eprintln!(
        "adkit: error: {}",
        adkit::message::one_line(&one_line(&e.render().to_string(), &args))
    );
    ExitCode::from(2)
}

/// clap's rendered error (`error: ...`, indented items, `tip: ...`,
/// `Usage: ...`, `For more information ...`) as one line with a hint.
fn one_line(rendered: &str, args: &[String]) -> String {
    let mut message = Vec::new();
    let mut tips = Vec::new();
    for line in rendered.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if let Some(m) = line.strip_prefix("error:") {
            message.push(m.trim().to_string());
        } else if let Some(t) = line.strip_prefix("tip:") {
            tips.push(t.trim().to_string());
        } else if line.starts_with("Usage:") || line.starts_with("For more information") {
            continue;
        } else if tips.is_empty() {
            // The items of "the following required arguments were not provided:".
            message.push(line.to_string());
        }
    }
    let mut out = message.join(" ");
    tips.push(format!("try '{} --help'", command_path(args)));
    out.push_str(&format!(" ({})", tips.join("; ")));
    out
}

/// `adkit` and the subcommands named on the command line, e.g.
/// `adkit montecarlo merge`.
fn command_path(args: &[String]) -> String {
    let mut cmd = cli::Cli::command();
    let mut path = vec!["adkit".to_string()];
    for a in args.iter().skip(1) {
        let Some(sub) = cmd.find_subcommand(a).cloned() else {
            if a.starts_with('-') {
                continue;
            }
            break;
        };
        path.push(a.clone());
        cmd = sub;
    }
    path.join(" ")
}
