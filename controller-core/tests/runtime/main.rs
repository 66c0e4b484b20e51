//! controller-core's tests, one binary: the codec, the delay line, the closed loops, the Q31 kernel, robustness, sections, sizes, swaps and windup.

mod common;

mod blob;
mod delay;
mod exact_law;
mod exact_windup_and_swap;
mod full_scale;
mod loops;
mod q31_kernel;
mod robustness;
mod sections;
mod sizes;
mod swap;
mod windup;
