//! The plant model's algebra: real polynomials, their roots, rational
//! functions, and the Padé approximation of the delay.
//!
//! `poly` and `roots` refer to each other on purpose: a polynomial's roots
//! need the polynomial, and building a polynomial from roots is a
//! polynomial operation.

pub mod pade;
pub mod poly;
pub mod rational;
pub mod roots;
