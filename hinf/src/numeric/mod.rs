//! Numerical building blocks shared by the stages: frequency grids
//! ([`grid`]), one-dimensional search and root finding ([`optimize`]), and
//! double-double arithmetic for reference computations ([`dd`]).

pub mod dd;
pub mod grid;
pub mod optimize;
