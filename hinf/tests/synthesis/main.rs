//! The synthesis: the paper's designs, typed errors, the Hankel-norm oracle of step 4, the Padé coefficients, random plants, regressions.

mod synth;
mod synth_errors;
mod synth_hankel;
mod synth_noise;
mod synth_pade;
mod synth_prop;
mod synth_regressions;
