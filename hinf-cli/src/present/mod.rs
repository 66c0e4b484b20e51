//! Presentation: line plots as SVG and CSV ([`plot`]) and the paper's
//! figures drawn from the library's results ([`figures`]).

pub mod figures;
pub mod plot;
