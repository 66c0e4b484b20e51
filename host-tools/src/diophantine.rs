//! The coupled Diophantine equations of step 2 (F, G, H).
