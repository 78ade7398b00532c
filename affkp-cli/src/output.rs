//! What every subcommand shares for talking to the user: printing results
//! to stdout (a closed pipe ends the command quietly, as Unix tools do),
//! one style of error message, and the checks of count and number flags.
//!
//! Error style: `error: <what was wrong> (<which file or flag>): <why>`,
//! then what is allowed; each cause is printed once, even when a library
//! error repeats its source's text.

use std::fmt::Display;
use std::io::Write;
use std::process::ExitCode;

/// The marker error for a closed stdout.
#[derive(Debug)]
pub struct ClosedStdout;

impl Display for ClosedStdout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("stdout is closed")
    }
}

impl std::error::Error for ClosedStdout {}

/// Prints `text` and a newline to stdout.
///
/// # Errors
/// [`ClosedStdout`] when the reader went away (a broken pipe); other write
/// errors as they are.
pub fn print(text: impl Display) -> anyhow::Result<()> {
    write_stdout(format_args!("{text}\n"))
}

/// Prints `text` to stdout as it is (no newline added).
///
/// # Errors
/// As [`print`].
pub fn print_raw(text: impl Display) -> anyhow::Result<()> {
    write_stdout(format_args!("{text}"))
}

fn write_stdout(args: std::fmt::Arguments<'_>) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_fmt(args).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(ClosedStdout.into()),
        Err(e) => Err(anyhow::Error::new(e).context("cannot write to stdout")),
    }
}

/// Reads and parses the JSON file `path` that holds `what`: the CLI's one
/// JSON reader (affkp-core's bounded [`affkp_core::read_json`]). A file
/// that does not parse as `what` reads `<path> is not a valid <what> file:
/// <why, with line and column>`; other failures (missing, too large) name
/// `what` and the file.
///
/// # Errors
/// As said.
pub fn read_json<T: serde::de::DeserializeOwned>(
    path: &std::path::Path,
    what: &str,
) -> anyhow::Result<T> {
    affkp_core::read_json(path).map_err(|e| match e {
        affkp_core::CoreError::Json { path, source } => {
            anyhow::anyhow!("{} is not a valid {what} file: {source}", path.display())
        }
        other => anyhow::Error::new(other).context(format!("reading {what}")),
    })
}

/// Writes a note to stderr (ignored when stderr is closed).
pub fn note(text: impl Display) {
    let _ = writeln!(std::io::stderr(), "{text}");
}

/// The one-line message of `err`: its context and causes joined by `: `,
/// a cause left out when the text so far already says it (library errors
/// often print their source inside their own message).
pub fn message(err: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in err.chain() {
        let part = cause.to_string();
        if part.is_empty() || text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

/// The exit of a subcommand: success, quiet success for a closed stdout,
/// or `error: MESSAGE` on stderr and a failure code.
pub fn exit(result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if closed_stdout(&e) => ExitCode::SUCCESS,
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "error: {}", message(&e));
            ExitCode::FAILURE
        }
    }
}

fn closed_stdout(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.is::<ClosedStdout>()
            || c.downcast_ref::<std::io::Error>()
                .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// The error for a flag whose value is outside what is allowed:
/// `invalid --FLAG VALUE: ALLOWED`.
pub fn bad_flag(flag: &str, value: impl Display, allowed: impl Display) -> anyhow::Error {
    anyhow::anyhow!("invalid {flag} {value}: {allowed}")
}

/// Checks a network's `--points` per image: 1 to 2^22.
///
/// # Errors
/// [`bad_flag`] naming `--points` and the allowed range.
pub fn check_points(value: usize) -> anyhow::Result<()> {
    check_count("--points", value, 1 << 22, "points per image")?;
    if value == 0 {
        return Err(bad_flag("--points", 0, "at least 1"));
    }
    Ok(())
}

/// Checks a count flag against its upper bound.
///
/// # Errors
/// [`bad_flag`] naming the flag and the bound, and why it exists.
pub fn check_count(flag: &str, value: usize, max: usize, why: &str) -> anyhow::Result<()> {
    if value > max {
        return Err(bad_flag(flag, value, format!("at most {max} ({why})")));
    }
    Ok(())
}
