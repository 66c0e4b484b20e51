//! The design file: TOML schema, parsing and validation into a [`Design`].
