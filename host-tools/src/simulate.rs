//! Continuous-time simulation of the loop with the exact delay.
