//! Exact stability tests with the true delay e^(−sT): Nyquist, delay margin.
