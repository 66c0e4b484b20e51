//! SVG plots with plotters.
