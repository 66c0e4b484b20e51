//! Presentation: line plots as SVG and CSV ([`plot`]), the paper's
//! figures drawn from the library's results ([`figures`]), the cost each
//! scenario achieves on the real plant against the weight gain
//! ([`cost_figures`]) and the figures of any design file ([`design_figures`]).

pub mod cost_figures;
pub mod design_figures;
pub mod figures;
pub mod plot;
