//! Agreement with the Padé-N limit of the polynomial synthesis.
