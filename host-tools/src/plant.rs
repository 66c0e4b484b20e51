//! The exact (ZOH) discrete plant B/A·e^(−sT) with C/A noise.
