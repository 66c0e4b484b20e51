//! The discrete loop stepper shared by the in-process simulation and the plant process.
