//! Code generation: Rust const tables and postcard blobs.
