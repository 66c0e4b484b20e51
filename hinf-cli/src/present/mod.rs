//! Presentation: line plots as SVG and CSV ([`plot`]), the paper's
//! figures drawn from the library's results ([`figures`]) and the figures of
//! any design file ([`design_figures`]).

pub mod design_figures;
pub mod figures;
pub mod plot;
