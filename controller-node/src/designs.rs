//! The coefficient sets generated at build time from `designs/*.toml`.
//! (Filled in by the code-generation work: `build.rs` writes them into OUT_DIR.)
