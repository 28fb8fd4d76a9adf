//! `hybridsim` command-line tool: a thin layer over the library.

mod cli;

use clap::error::ErrorKind;
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let parsed = match cli::Cli::try_parse() {
        Ok(p) => p,
        Err(e)
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) =>
        {
            // Help and version go to stdout: a failed write is an error too.
            let printed = if cli::out::stdout_closed() {
                Err(std::io::Error::from_raw_os_error(libc::EBADF))
            } else {
                e.print()
            };
            return match printed {
                Ok(()) => ExitCode::SUCCESS,
                Err(err) if err.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
                Err(err) => {
                    cli::out::note(&format!("error: {}: {err}", cli::out::STDOUT));
                    ExitCode::from(cli::EXIT_FAILURE)
                }
            };
        }
        Err(e) => {
            // clap's message spans several lines (usage, hints); keep the first, so
            // every rejection is one line.
            let text = e.to_string();
            let first = text
                .lines()
                .next()
                .unwrap_or("invalid arguments")
                .trim_start_matches("error: ");
            cli::out::note(&format!("error: {first} (see --help)"));
            return ExitCode::from(cli::EXIT_USAGE);
        }
    };
    // The kernels compiled for dimensions up to 16 give the same bits as the
    // runtime-sized ones; `HYBRIDSIM_KERNELS=runtime` runs the latter, to check that.
    match std::env::var_os(cli::KERNELS_VAR) {
        None => {}
        Some(v) if v == "sized" => {}
        Some(v) if v == "runtime" => hybridsim::integrate::set_sized_kernels(false),
        Some(v) => {
            cli::out::note(&format!(
                "error: {} must be `sized` or `runtime`, not `{}`",
                cli::KERNELS_VAR,
                v.to_string_lossy()
            ));
            return ExitCode::from(cli::EXIT_USAGE);
        }
    }
    match cli::run(parsed) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if cli::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the context chain joined, so scripts can grep it.
            let msg = e
                .chain()
                .map(|c| c.to_string())
                .collect::<Vec<_>>()
                .join(": ");
            // A message spanning lines (from a dependency) still prints as one.
            let msg = msg.lines().collect::<Vec<_>>().join("; ");
            cli::out::note(&format!("error: {msg}"));
            ExitCode::from(cli::exit_code(&e))
        }
    }
}
