//! `hinf tune FILE [--certificate paper|tight] [--margin 1.0] [--json]`.

use std::io::IsTerminal;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};

use crate::{CmdResult, Failure};
use hinf::analysis::certificate::Form;
use hinf::analysis::tune::{TuneResult, tune_with_progress};
use hinf::design::Design;

/// Which certificate the tuned design must pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum CertificateArg {
    /// The paper's bounds (section 3).
    Paper,
    /// The tight bounds.
    Tight,
}

impl From<CertificateArg> for Form {
    fn from(c: CertificateArg) -> Form {
        match c {
            CertificateArg::Paper => Form::Paper,
            CertificateArg::Tight => Form::Tight,
        }
    }
}

/// Arguments of `hinf tune`.
#[derive(Debug, Args)]
pub struct TuneArgs {
    /// The design file (TOML).
    pub file: PathBuf,
    /// The certificate to pass.
    #[arg(long, value_enum, default_value = "paper")]
    pub certificate: CertificateArg,
    /// The certificate margin must be below this.
    #[arg(long, default_value_t = 1.0)]
    pub margin: f64,
    /// Print exactly one JSON object on stdout (no progress bar).
    #[arg(long)]
    pub json: bool,
}

fn summary(r: &TuneResult, file: &std::path::Path) -> String {
    let mut s = format!("design        {}\n", file.display());
    s += &format!(
        "k             {:.6} (k = {:.6} fails; M weight numerator {:?})\n",
        r.k, r.k_fail, r.m_num
    );
    s += &format!("lambda        {:.8}\n", r.lambda);
    s += &format!(
        "margin        {:.6} at ω = {:.4} rad/s\n",
        r.margin, r.certificate.worst_omega
    );
    s += &format!(
        "delay margin  {}\n",
        if r.delay_margin.is_finite() {
            format!("{:.4} s", r.delay_margin)
        } else {
            "infinite".into()
        }
    );
    s += &format!(
        "monotone      {} over k in [{:.6}, {:.6}] ({} evaluations)\n",
        if r.monotone {
            "yes"
        } else {
            "NO: the margin is not monotone in k; k is a passing scale but maybe not the smallest"
        },
        r.bracket[0],
        r.bracket[1],
        r.scan.len()
    );
    s
}

/// Run `hinf tune`.
pub fn run(args: TuneArgs) -> CmdResult {
    let design = Design::load(&args.file)?;
    let bar = if args.json || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new_spinner();
        if let Ok(style) = ProgressStyle::with_template("{spinner} tune [{pos}] {msg}") {
            b.set_style(style);
        }
        b
    };
    let outcome = tune_with_progress(&design, args.certificate.into(), args.margin, &mut |s| {
        bar.inc(1);
        bar.set_message(format!(
            "{}: k = {:.6}, margin = {:.6}",
            s.phase, s.k, s.margin
        ));
    });
    bar.finish_and_clear();
    let r = outcome.map_err(|e| {
        if e.is_invalid_design() {
            Failure::Invalid(e.to_string())
        } else {
            Failure::Other(anyhow::anyhow!("{e}"))
        }
    })?;
    if args.json {
        /// `--json`: the result under the design's name, as every command's JSON.
        #[derive(serde::Serialize)]
        struct Named<'a, T> {
            name: &'a str,
            #[serde(flatten)]
            result: &'a T,
        }
        let named = Named {
            name: &design.name,
            result: &r,
        };
        let v = serde_json::to_value(&named).map_err(|e| Failure::Other(e.into()))?;
        println!("{v}");
    } else {
        print!("{}", summary(&r, &args.file));
    }
    Ok(())
}
