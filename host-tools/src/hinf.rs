//! The H∞ synthesis: bounds, the λ iteration and the controller (steps 3–5).
