//! `hinf`, the command line: one file per verb in `command/` (arguments →
//! library calls → presentation), text, JSON, plots and figures in
//! `present/`. The numerics live in the `hinf` library, the loop's process
//! contract in `hinf-loop`.
//!
//! Exit status, one per kind of error whatever the command: 0 on success, 2
//! for invalid input (a design, a blob, an argument; one line on stderr
//! naming the violated condition, and for a design file the file, and the
//! line and column when known: `designs/x.toml:12:5: …`), 1 for anything else
//! (a numerical or certificate failure, writing an output, a process).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod command;
mod export;
mod present;

use command::{
    analyze, bench, codegen, demo, figures, inspect, plant, response, run, simulate, synth, tune,
};

/// Robust H∞ control of time-delay processes: synthesis, analysis, code
/// generation and the loop across processes.
#[derive(Debug, Parser)]
#[command(name = "hinf", version, about)]
pub struct Cli {
    /// What to do; without a command, `demo` runs the paper's example.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The `hinf` subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Synthesise the optimal H∞ controller of a design file.
    Synth(synth::SynthArgs),
    /// Certificates, exact stability with the true delay, margins and step metrics.
    Analyze(analyze::AnalyzeArgs),
    /// The smallest scale k of the M weight whose design passes a certificate
    /// (the most aggressive certified design); `--out` writes it.
    Tune(tune::TuneArgs),
    /// Step response of the loop with the exact delay.
    Simulate(simulate::SimulateArgs),
    /// Frequency response: the whole controller and |S|, |T|, |M| with the true delay (CSV or JSON).
    Response(response::ResponseArgs),
    /// Figures of design files (Bode, sensitivities, certificates, Nyquist, step), or the paper's.
    Figures(figures::FiguresArgs),
    /// Discretise, quantise and write the coefficient set (Rust source, blob, report).
    Codegen(codegen::CodegenArgs),
    /// Decode and validate a coefficient blob.
    Inspect(inspect::InspectArgs),
    /// The ZOH-exact discrete plant, its schedule and order of operations, for a foreign simulator.
    Plant(plant::PlantArgs),
    /// Run the loop across processes over iceoryx2.
    Run(run::RunArgs),
    /// Latency, jitter and synthesis benchmarks.
    Bench(bench::BenchArgs),
    /// The main job: the whole pipeline on the paper's example.
    Demo(demo::DemoArgs),
}

/// A failed command: what `main` turns into an exit status.
#[derive(Debug)]
pub enum Failure {
    /// Invalid input (a design, a blob, an argument; an input file that
    /// cannot be read): exit status 2.
    Invalid(String),
    /// Anything else: exit status 1.
    Other(anyhow::Error),
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Other(e)
    }
}

/// A design file that cannot be read or is invalid is invalid input; the
/// message names the file (and the line and column when known).
impl From<hinf::design::DesignError> for Failure {
    fn from(e: hinf::design::DesignError) -> Self {
        Failure::Invalid(e.to_string())
    }
}

/// One line, whatever the message holds: its lines trimmed and joined by `; `.
pub(crate) fn one_line(msg: impl std::fmt::Display) -> String {
    msg.to_string()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// What every command returns.
pub type CmdResult = Result<(), Failure>;

/// Parse the arguments, run the command and map the outcome to an exit status.
fn main() -> ExitCode {
    quiet_on_closed_pipe();
    let cli = Cli::parse();
    let outcome = match cli.command {
        Some(Command::Synth(a)) => synth::run(a),
        Some(Command::Analyze(a)) => analyze::run(a),
        Some(Command::Tune(a)) => tune::run(a),
        Some(Command::Simulate(a)) => simulate::run(a),
        Some(Command::Response(a)) => response::run(a),
        Some(Command::Figures(a)) => figures::run(a),
        Some(Command::Codegen(a)) => codegen::run(a),
        Some(Command::Inspect(a)) => inspect::run(a),
        Some(Command::Plant(a)) => plant::run(a),
        Some(Command::Run(a)) => run::run(a),
        Some(Command::Bench(a)) => bench::run(a),
        Some(Command::Demo(a)) => demo::run(a),
        None => demo::run(demo::DemoArgs::default()),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Invalid(msg)) => {
            eprintln!("hinf: invalid input: {}", one_line(msg));
            ExitCode::from(2)
        }
        Err(Failure::Other(e)) => {
            eprintln!("hinf: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// A closed stdout pipe (`hinf synth … | head -1`) ends the command quietly,
/// as it does a C tool, instead of a "failed printing to stdout" panic (exit
/// 101): Rust ignores SIGPIPE at start-up, so restore the default action.
fn quiet_on_closed_pipe() {
    // SAFETY: `signal` with SIG_DFL installs no handler of ours; it runs
    // before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
