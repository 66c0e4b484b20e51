//! Spectral factorisation of even polynomials.
