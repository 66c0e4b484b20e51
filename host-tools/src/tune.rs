//! Auto-tuning of the M weight's gain against a certificate.
