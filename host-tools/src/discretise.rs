//! Discretisation of C0(s) and of the Smith model G0(s).
