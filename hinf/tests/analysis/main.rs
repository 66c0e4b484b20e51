//! The analysis: certificates, the exact delay Nyquist test, the continuous simulation, tuning.

mod analysis_certificates;
mod analysis_nyquist;
mod analysis_simulate;
mod analysis_tune;
