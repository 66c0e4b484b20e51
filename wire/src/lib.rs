//! The samples that cross processes: defined once, used by both the plant and
//! the controller process (iceoryx2 identifies a payload type by its name).
#![deny(missing_docs)]
