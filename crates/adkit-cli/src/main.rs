//! `adkit`: the command-line tool. Thin: it parses arguments, reads and
//! writes files, and maps errors to exit codes (0 success, 1 analysis
//! failure, 2 bad input). Physics lives in the `adkit` crate, formatting in
//! `adkit-report`. SIGINT and SIGTERM end it as those signals do (status
//! 130 and 143 in a shell), after undoing an output folder being written.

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
    handle_interrupts();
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

/// On the first SIGINT or SIGTERM: undoes the output folder being written,
/// if any (its staging folder removed, the folder it replaces put back:
/// [`adkit_outdir::interrupt_cleanup`]), then ends the process by that
/// signal with its default action, so that the parent sees death by the
/// signal (a shell's status 130 or 143). The signals are received on a
/// thread of their own, where taking locks and touching files is safe. A
/// signal the parent left ignored (SIGINT for a script's background job)
/// stays ignored.
#[cfg(unix)]
fn handle_interrupts() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let handled: Vec<i32> = [SIGINT, SIGTERM]
        .into_iter()
        .filter(|&s| !ignored(s))
        .collect();
    if handled.is_empty() {
        return;
    }
    // Registered on the receiving thread, which main waits for: if either
    // fails, the default actions stay (killed at once, no cleanup).
    let (ready, registered) = std::sync::mpsc::channel();
    let spawned = std::thread::Builder::new()
        .name("adkit-signals".into())
        .spawn(move || {
            let signals = signal_hook::iterator::Signals::new(&handled);
            let _ = ready.send(());
            let Ok(mut signals) = signals else {
                return;
            };
            if let Some(signal) = signals.forever().next() {
                if let Err(e) = adkit_outdir::interrupt_cleanup() {
                    // Not eprintln: a closed stderr must not stop the exit.
                    use std::io::Write;
                    let _ = writeln!(std::io::stderr(), "adkit: warning: {e}");
                }
                let _ = signal_hook::low_level::emulate_default_handler(signal);
                // Not reached (the default action ends the process); the
                // conventional status all the same.
                std::process::exit(128 + signal);
            }
        });
    if spawned.is_ok() {
        let _ = registered.recv();
    }
}

#[cfg(not(unix))]
fn handle_interrupts() {}

/// True when `signal` was left ignored by the parent process.
#[cfg(unix)]
fn ignored(signal: libc::c_int) -> bool {
    // SAFETY: sigaction with no new action only reads the current one into
    // `old`, a plain C struct for which all zeroes is a valid value.
    unsafe {
        let mut old: libc::sigaction = std::mem::zeroed();
        libc::sigaction(signal, std::ptr::null(), &mut old) == 0
            && old.sa_sigaction == libc::SIG_IGN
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
