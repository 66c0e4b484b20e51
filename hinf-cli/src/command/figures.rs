//! `hinf figures [FILE...] --out DIR`.

use std::path::PathBuf;

use clap::Args;

use crate::present::design_figures::{design_figures, exact_design_figures, write};
use crate::present::figures::write_all;
use crate::{CmdResult, Failure};
use hinf::analysis::certificate::Certificates;
use hinf::design::Design;
use hinf::synthesis::designed::{Designed, design as design_of};

/// Arguments of `hinf figures`.
#[derive(Debug, Args)]
pub struct FiguresArgs {
    /// Design files (TOML) to draw: Bode, sensitivities, certificates,
    /// Nyquist and step response of each (an exact design's too), named
    /// from the design's name.
    /// Without files, the paper's figures.
    pub files: Vec<PathBuf>,
    /// The directory to write the SVG and CSV files into (created if missing).
    #[arg(long, default_value = "figures")]
    pub out: PathBuf,
}

/// Run `hinf figures`.
pub fn run(args: FiguresArgs) -> CmdResult {
    let other = |e: crate::present::figures::FigureError| Failure::Other(anyhow::anyhow!("{e}"));
    if args.files.is_empty() {
        for p in write_all(&args.out).map_err(other)? {
            println!("{}", p.display());
        }
        return Ok(());
    }
    // Every file is loaded and synthesised before anything is written.
    let mut drawn = Vec::new();
    for file in &args.files {
        let design = Design::load(file)?;
        let syn = match design_of(&design.problem).map_err(crate::synth::designed_failure)? {
            Designed::Polynomial(syn) => syn,
            Designed::Exact(e) => {
                // A delay beyond the analysis grid's limit is the design's fault (exit 2).
                if let Err(err) = hinf::analysis::exact_loop::analysis_grid(&e)
                    && err.is_invalid_input()
                {
                    return Err(Failure::Invalid(err.to_string()));
                }
                drawn.push(exact_design_figures(&design, &e).map_err(other)?);
                continue;
            }
        };
        // A delay beyond the certificate grid's limit is the design's fault (exit 2), as in analyze.
        if let Err(e) = Certificates::of(&syn)
            && e.is_invalid_input()
        {
            return Err(Failure::Invalid(e.to_string()));
        }
        drawn.push(design_figures(&design, &syn).map_err(other)?);
    }
    for d in &drawn {
        for note in &d.notes {
            eprintln!("hinf: note: {}", crate::one_line(note));
        }
        for p in write(&d.figures, &args.out).map_err(other)? {
            println!("{}", p.display());
        }
    }
    Ok(())
}
