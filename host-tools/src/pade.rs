//! Padé approximants [n/n] of e^(−sT).
