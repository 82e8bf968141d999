//! The `voxarm` command line: one file per subcommand, each a thin call into the engine.
//!
//! Every subcommand that reports takes `--json` and then prints exactly one JSON object on
//! stdout (also on failure, the command line's own mistakes included: `{"error": "..."}`);
//! otherwise it prints text for people. Every failure exits with 1; 2 is kept for "only some
//! cameras could be solved".

use std::ffi::OsString;
use std::path::PathBuf;

use clap::error::ErrorKind;
use clap::{Parser, Subcommand};

pub mod background;
pub mod bench;
pub mod calib_exchange;
pub mod calibrate;
pub mod carve;
pub mod import;
pub mod intrinsics;
pub mod new;
pub mod points;
pub mod pose;
pub mod set;
pub mod skin;
pub mod studio;
pub mod track;

#[derive(Debug, Parser)]
#[command(
    name = "voxarm",
    version,
    about = "Markerless arm motion capture from calibrated cameras"
)]
pub struct Cli {
    /// Project to open in the workbench (default: the built-in demo).
    #[arg(long, global = false)]
    pub project: Option<PathBuf>,
    /// Open the workbench, visit every panel (tracking once for the Track panel), save a
    /// screenshot of each into this folder as `workbench_PANEL.png`, and quit.
    #[arg(long, global = false, value_name = "DIR")]
    pub screenshots: Option<PathBuf>,
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Solve every camera's projection matrix from the clicked reference points.
    Calibrate(calibrate::Args),
    /// Solve each camera's lens (K, k1, k2) from its chessboard pictures.
    Intrinsics(intrinsics::Args),
    /// Silhouettes and visual hull of one frame (coverage, blame, PLY export).
    Carve(carve::Args),
    /// Estimate each camera's background from the sequence (no shot of the empty scene).
    Background(background::Args),
    /// Time each stage over many frames (medians).
    Bench(bench::Args),
    /// Track the sequence: carve, fit, AR Kalman filter (on, off or both), against truth.
    Track(track::Args),
    /// Render the synthetic studio: a 4-camera project with exact ground truth.
    Studio(studio::Args),
    Import(import::Args),
    /// Import or export a calibration (OpenCV YAML/JSON, Anipose TOML, Middlebury, 3x4 matrices).
    Calib(calib_exchange::Args),
    /// Make a project from folders of frames, videos or quad-split footage.
    New(new::Args),
    /// Import or export the clicked calibration points as CSV.
    Points(points::Args),
    /// Show or set the initial pose and the arm model.
    Pose(pose::Args),
    /// Set project settings by dotted key (grid, silhouette, carve, fit, filter...).
    Set(set::Args),
    /// Learn the recording's skin colour from boxes marked on a frame.
    Skin(skin::Args),
}

/// An on/off switch for flags like `--occlusion on`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

impl OnOff {
    pub fn is_on(self) -> bool {
        self == OnOff::On
    }
}

/// Exit code of every failure, the command line's mistakes included.
pub const EXIT_FAILURE: i32 = 1;

/// Parses the command line (`args` with the program name first). On a mistake (unknown flag,
/// missing or bad value) prints it, as one `{"error"}` object on stdout when `--json` is among
/// the arguments, as text on stderr otherwise, and returns the exit code; `--help` and
/// `--version` print as usual and return 0.
pub fn parse<I, T>(args: I) -> Result<Cli, i32>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let args: Vec<OsString> = args.into_iter().map(Into::into).collect();
    let e = match Cli::try_parse_from(&args) {
        Ok(cli) => return Ok(cli),
        Err(e) => e,
    };
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        // Printing help can only fail on a closed stdout, where nothing can be said anyway.
        let _ = e.print();
        return Err(0);
    }
    if wants_json(&args) {
        say(&format!(
            "{}\n",
            serde_json::json!({ "error": argument_error_text(&e) })
        ));
    } else {
        let _ = e.print();
    }
    Err(EXIT_FAILURE)
}

/// Whether `--json` is one of the options (before a `--` that ends them).
fn wants_json(args: &[OsString]) -> bool {
    args.iter()
        .skip(1)
        .take_while(|a| *a != "--")
        .any(|a| a == "--json")
}

/// A clap error on one line: its message, tip and usage joined by "; ", without the
/// "error: " clap starts with.
fn argument_error_text(e: &clap::Error) -> String {
    let rendered = e.render().to_string();
    let lines: Vec<&str> = rendered
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let text = lines.join("; ");
    text.strip_prefix("error: ").unwrap_or(&text).to_string()
}

/// Runs a subcommand; returns the process exit code.
pub fn run(command: Command) -> i32 {
    match command {
        Command::Calibrate(args) => report(args.json, calibrate::run(&args)),
        Command::Studio(args) => report(args.json, studio::run(&args)),
        Command::Intrinsics(args) => report(args.json, intrinsics::run(&args)),
        Command::Carve(args) => report(args.json, carve::run(&args)),
        Command::Background(args) => report(args.json, background::run(&args)),
        Command::Bench(args) => report(args.json, bench::run(&args)),
        Command::Track(args) => report(args.json, track::run(&args)),
        Command::Import(args) => report(args.json, import::run(&args)),
        Command::Calib(args) => report(args.json, calib_exchange::run(&args)),
        Command::New(args) => report(args.json, new::run(&args)),
        Command::Points(args) => report(args.json, points::run(&args)),
        Command::Pose(args) => report(args.json, pose::run(&args)),
        Command::Set(args) => report(args.json, set::run(&args)),
        Command::Skin(args) => report(args.json, skin::run(&args)),
    }
}

/// Writes `text` to stdout. A reader that closed the pipe early (`voxarm ... | head`) has
/// taken what it wanted: the rest is dropped instead of panicking as `print!` does; the work
/// itself is done and saved by then, so the exit code stays the outcome's.
fn say(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|()| out.flush());
}

/// Prints a subcommand's outcome: the JSON object (or `{"error"}`) with `--json`, text otherwise.
fn report(json: bool, outcome: anyhow::Result<Outcome>) -> i32 {
    match outcome {
        Ok(outcome) => {
            if json {
                say(&format!("{}\n", outcome.json));
            } else {
                say(&outcome.text);
            }
            outcome.exit_code
        }
        Err(e) => {
            let message = chain_text(&e);
            if json {
                say(&format!("{}\n", serde_json::json!({ "error": message })));
            } else {
                eprintln!("error: {message}");
            }
            EXIT_FAILURE
        }
    }
}

/// The error and its causes, "context: error: cause", leaving out a cause whose words the
/// message before it already holds (many errors quote their source).
fn chain_text(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

/// What a subcommand produced: both renderings, and the exit code (non-zero on partial failure).
pub struct Outcome {
    pub json: serde_json::Value,
    pub text: String,
    pub exit_code: i32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("grid: {source}")]
    struct Quoting {
        source: std::io::Error,
    }

    #[test]
    fn a_cause_the_message_already_quotes_is_said_once() {
        let inner = std::io::Error::other("voxel size -1 cm is not positive");
        let e = anyhow::Error::new(Quoting { source: inner }).context("saving p.json");
        assert_eq!(
            chain_text(&e),
            "saving p.json: grid: voxel size -1 cm is not positive"
        );
        let plain = anyhow::anyhow!("disk full").context("writing x");
        assert_eq!(chain_text(&plain), "writing x: disk full");
    }

    #[test]
    fn argument_mistakes_are_one_line_and_json_is_seen_before_a_double_dash() {
        let Err(e) = Cli::try_parse_from(["voxarm", "carve", "p.json", "--frmae", "3"]) else {
            panic!("a misspelt flag parsed");
        };
        let text = argument_error_text(&e);
        assert!(!text.contains('\n') && !text.starts_with("error"), "{text}");
        assert!(text.contains("--frmae") && text.contains("Usage"), "{text}");
        let args = |a: &[&str]| a.iter().map(OsString::from).collect::<Vec<_>>();
        assert!(wants_json(&args(&["voxarm", "carve", "--json", "p"])));
        assert!(!wants_json(&args(&["voxarm", "set", "p", "--", "--json"])));
        assert!(
            !wants_json(&args(&["--json"])),
            "the program name is not an option"
        );
    }
}
