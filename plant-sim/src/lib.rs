//! The simulated plant process: the exact discrete plant of `host_tools::plant`
//! with noise and pacing, talking to the controller over iceoryx2.
#![deny(missing_docs)]
