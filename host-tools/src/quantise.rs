//! Q31 quantisation and the quantisation report.
