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
            cli::out::note(&format!("error: {} (see --help)", one_line(&e.to_string())));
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
            let msg = joined(e.chain().map(|c| c.to_string()));
            // A message spanning lines (from a dependency) still prints as one.
            let msg = msg.lines().collect::<Vec<_>>().join("; ");
            cli::out::note(&format!("error: {msg}"));
            ExitCode::from(cli::exit_code(&e))
        }
    }
}

/// clap's message in one line. It spans several (usage, hints): the first
/// line is kept, and when it ends in a colon, the indented lines that
/// complete it (`the following required arguments were not provided:` then
/// one line per argument) are joined to it.
fn one_line(text: &str) -> String {
    let mut lines = text.lines();
    let first = lines
        .next()
        .unwrap_or("invalid arguments")
        .trim_start_matches("error: ");
    if !first.ends_with(':') {
        return first.to_string();
    }
    let items: Vec<&str> = lines
        .take_while(|l| l.starts_with(char::is_whitespace) && !l.trim().is_empty())
        .map(str::trim)
        .collect();
    if items.is_empty() {
        first.trim_end_matches(':').to_string()
    } else {
        format!("{first} {}", items.join(", "))
    }
}

/// An error chain's messages joined by `: `, skipping a cause whose message
/// already ends the text: an error that prints its source and also returns
/// it from `source()` would otherwise say it twice.
fn joined(messages: impl Iterator<Item = String>) -> String {
    let mut text = String::new();
    for m in messages {
        if text.is_empty() {
            text = m;
        } else if !text.ends_with(&m) {
            text.push_str(": ");
            text.push_str(&m);
        }
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clap_lists_are_joined_to_their_line() {
        let text = "error: the following required arguments were not provided:\n  \
                    --param <PARAM>\n  <DIRS>...\n\nUsage: hybridsim merge\n";
        assert_eq!(
            one_line(text),
            "the following required arguments were not provided: --param <PARAM>, <DIRS>..."
        );
        let text = "error: unexpected argument '--x' found\n\n  tip: ...\n\nUsage: hybridsim\n";
        assert_eq!(one_line(text), "unexpected argument '--x' found");
    }

    #[test]
    fn a_cause_already_printed_is_not_repeated() {
        let chain = ["journal j: denied (os error 1)", "denied (os error 1)"];
        assert_eq!(
            joined(chain.iter().map(|s| s.to_string())),
            "journal j: denied (os error 1)"
        );
        let chain = ["in config file c", "invalid k_p = -1"];
        assert_eq!(
            joined(chain.iter().map(|s| s.to_string())),
            "in config file c: invalid k_p = -1"
        );
    }
}
