//! The paper's robust-stability certificates and their tight versions.
