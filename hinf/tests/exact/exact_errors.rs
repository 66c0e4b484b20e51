//! Typed errors naming the assumption that fails.
