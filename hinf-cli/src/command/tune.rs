//! `hinf tune FILE [--certificate paper|tight] [--margin 1.0] [--out FILE [--force]] [--json]`.

use std::io::{IsTerminal, Write as _};
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use crate::{CmdResult, Failure};
use hinf::analysis::certificate::Form;
use hinf::analysis::tune::{TuneError, TuneResult, tune_with_progress};
use hinf::design::{Design, MAX_NAME_LEN};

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
#[command(after_help = "\
k (JSON `k`) is a scale on the design file's own M weight: k = 1 is the file's weight, and the \
tuned weight is k times its numerator (`m_num`; for `m = { form, k }` the form's k times k). \
The certificate's delay bound K is `certificate.delay_bound` (s). A delay bound of 0 needs no \
tuning: tune says why and exits 0 (JSON `tuning_needed`: false).")]
pub struct TuneArgs {
    /// The design file (TOML).
    pub file: PathBuf,
    /// The certificate to pass.
    #[arg(long, value_enum, default_value = "paper")]
    pub certificate: CertificateArg,
    /// The largest certificate margin accepted, in (0, 1]: 1 gives the most
    /// aggressive certified design, smaller values more robust (slower) ones.
    #[arg(long, default_value_t = 1.0)]
    pub margin: f64,
    /// Write the tuned design to this TOML file (named `<name>-tuned`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite the `--out` file if it exists.
    #[arg(long, requires = "out")]
    pub force: bool,
    /// Print exactly one JSON object on stdout (no progress bar).
    #[arg(long)]
    pub json: bool,
}

/// The suffix of a tuned design's name.
const TUNED_SUFFIX: &str = "-tuned";

/// The tuned design's name: the original's with [`TUNED_SUFFIX`], the
/// original cut so that the whole fits [`MAX_NAME_LEN`]; checked by the
/// design-name rule.
fn tuned_name(original: &str) -> Result<String, Failure> {
    let keep = MAX_NAME_LEN - TUNED_SUFFIX.len();
    let head: String = original.chars().take(keep).collect();
    let name = format!("{head}{TUNED_SUFFIX}");
    hinf::design::check_name(&name).map_err(|rule| {
        Failure::Invalid(format!(
            "the tuned design's name {name:?} breaks the design-name rule ({rule})"
        ))
    })?;
    Ok(name)
}

/// Write `text` to `path`; an existing file is refused unless `force`
/// (exit 2, naming it). Without `force` the file is created exclusively, so
/// a file that appears meanwhile is not overwritten either.
fn write_new(path: &Path, text: &str, force: bool) -> Result<(), Failure> {
    let mut options = std::fs::OpenOptions::new();
    options.write(true);
    if force {
        options.create(true).truncate(true);
    } else {
        options.create_new(true);
    }
    let mut file = options.open(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            Failure::Invalid(format!(
                "--out {} exists: pass --force to overwrite it, or choose another file",
                path.display()
            ))
        } else {
            Failure::Other(anyhow::anyhow!("writing {}: {e}", path.display()))
        }
    })?;
    file.write_all(text.as_bytes())
        .map_err(|e| Failure::Other(anyhow::anyhow!("writing {}: {e}", path.display())))
}

fn seconds(t: Option<f64>) -> String {
    t.map_or("never".into(), |t| format!("{t:.3} s"))
}

fn summary(r: &TuneResult, name: &str, file: &Path, written: Option<(&Path, &str)>) -> String {
    let mut s = format!("design        {name} ({})\n", file.display());
    s += &format!(
        "k             {:.6} × the file's M weight (k = {:.6} fails)\n",
        r.k, r.k_fail
    );
    let w = &r.design.problem.weights;
    s += &format!(
        "M weight      {} (m_num = {:?}, m_den = {:?})\n",
        match &r.m_weight {
            Some(m) => m.formula(r.design.problem.plant.delay),
            None if w.m_den.degree() == 0 && w.m_den.to_desc() == [1.0] => w.m_num.to_string(),
            None => format!("({}) / ({})", w.m_num, w.m_den),
        },
        r.m_num,
        r.m_den
    );
    s += &format!("lambda        {:.8}\n", r.lambda);
    s += &format!(
        "margin        {:.6} at ω = {:.4} rad/s (K = {} s)\n",
        r.margin, r.certificate.worst_omega, r.certificate.delay_bound
    );
    s += &format!(
        "true delay    {}\n",
        if r.stable_with_true_delay {
            "stable"
        } else {
            "UNSTABLE"
        }
    );
    s += &format!(
        "delay margin  {}\n",
        if !r.stable_with_true_delay {
            "n/a (unstable)".into()
        } else if r.delay_margin.is_finite() {
            format!("{:.4} s", r.delay_margin)
        } else {
            "infinite".into()
        }
    );
    s += &format!(
        "Ms            {}\n",
        match (r.ms, r.ms_omega) {
            (Some(ms), Some(w)) => format!("{ms:.4} at ω = {w:.4} rad/s"),
            _ => "n/a (unstable)".into(),
        }
    );
    let m = &r.step;
    s += &format!(
        "step          overshoot {:.2} %, settling (2 %) {}, IAE {:.4}, peak |u| {:.4}{}\n",
        m.overshoot_pct,
        seconds(m.settling_time_2pct),
        m.iae,
        m.peak_control,
        if m.diverged { ", DIVERGED" } else { "" }
    );
    let sim = &r.design.sim;
    let (end, by_load) = crate::simulate::window_end(sim, sim.t_end);
    if let Some(n) = crate::simulate::not_settled(m, end, by_load, "raise [sim] t_end") {
        s += &format!("NOTE          {n}\n");
    }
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
    if let Some((path, tuned)) = written {
        s += &format!("written       {} (design {tuned})\n", path.display());
    }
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
    let r = match outcome {
        Ok(r) => r,
        Err(e @ TuneError::NoDelayUncertainty { .. }) => {
            let reason = e.to_string();
            if args.json {
                let v = json!({
                    "name": design.name,
                    "tuning_needed": false,
                    "reason": reason,
                    "delay_bound": 0.0,
                });
                println!("{v}");
            } else {
                println!("design        {} ({})", design.name, args.file.display());
                println!("{reason}");
                if let Some(out) = &args.out {
                    println!("nothing written to {}", out.display());
                }
            }
            return Ok(());
        }
        Err(e) if e.is_invalid_design() => return Err(Failure::Invalid(e.to_string())),
        Err(e) => return Err(Failure::Other(anyhow::anyhow!("{e}"))),
    };
    let mut written = None;
    if let Some(path) = &args.out {
        let mut tuned = r.design.clone();
        tuned.name = tuned_name(&design.name)?;
        let header = format!(
            "# Tuned by `hinf tune` from {} ({}): k = {} × its M weight, the smallest scale whose {} certificate margin is below {} (margin {}).\n",
            design.name,
            // One line whatever the path holds: the comment must end here.
            args.file.display().to_string().escape_debug(),
            r.k,
            match r.certificate.form {
                Form::Paper => "paper",
                Form::Tight => "tight",
            },
            args.margin,
            r.margin
        );
        write_new(path, &format!("{header}{}", tuned.to_toml()), args.force)?;
        written = Some((path.as_path(), tuned.name));
    }
    if args.json {
        /// `--json`: the result under the design's name, as every command's JSON.
        #[derive(serde::Serialize)]
        struct Named<'a> {
            name: &'a str,
            tuning_needed: bool,
            /// The file written by `--out`, and the tuned design's name in it.
            out: Option<serde_json::Value>,
            #[serde(flatten)]
            result: &'a TuneResult,
        }
        let named = Named {
            name: &design.name,
            tuning_needed: true,
            out: written
                .as_ref()
                .map(|(p, n)| json!({"path": p.display().to_string(), "name": n})),
            result: &r,
        };
        let v = serde_json::to_value(&named).map_err(|e| Failure::Other(e.into()))?;
        println!("{v}");
    } else {
        let shown = written.as_ref().map(|(p, n)| (*p, n.as_str()));
        print!("{}", summary(&r, &design.name, &args.file, shown));
    }
    Ok(())
}
