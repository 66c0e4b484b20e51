//! Second-order sections: pairing, ordering and scaling.
