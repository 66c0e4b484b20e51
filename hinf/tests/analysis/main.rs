//! The analysis: certificates, the exact delay Nyquist test, the margins and the true-delay range, frequency responses, the step metrics, the continuous simulation, tuning, the true cost on the real plant, a transport delay.

mod analysis_certificates;
mod analysis_margins;
mod analysis_metrics;
mod analysis_nyquist;
mod analysis_response;
mod analysis_simulate;
mod analysis_smith_offset;
mod analysis_transport_delay;
mod analysis_true_cost;
mod analysis_tune;
