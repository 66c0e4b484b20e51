//! The M weight by its form and gain: the paper's two weights on the control
//! sensitivity, written `m = { form = "ks", k = 0.5 }` in a design file's
//! `[weights]` instead of the coefficient lists `m_num`/`m_den`.
//!
//! | form     | Wr(s)              | the paper's use                                   |
//! |----------|--------------------|---------------------------------------------------|
//! | `"ks"`   | k·s                | designs (i) (delay neglected) and (iii) (Smith)   |
//! | `"pade"` | k·(1 + (π/T)·s)    | design (ii) (Padé model), T = `plant.delay`       |
//!
//! The form expands to the same polynomials the coefficient lists give
//! (`m_num = [k, 0]` and `[k·π/T, k]`, `m_den = [1]`), which is all the
//! synthesis sees; the design remembers the form so that `to_toml` writes it
//! back as the user wrote it.

use std::f64::consts::PI;

use serde::Serialize;

use crate::model::poly::Poly;

/// Which of the paper's M weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MWeightForm {
    /// `Wr = k·s`.
    Ks,
    /// `Wr = k·(1 + (π/T)·s)` with T the plant's delay, the paper's
    /// formula for design (ii): the weight rises above k from ω = T/π rad/s
    /// (the paper's text puts the break at π/T; the two differ by 10 % at
    /// its T = 3 s, by 10× at T = 10 s).
    Pade,
}

impl MWeightForm {
    /// The name in a design file.
    pub fn name(self) -> &'static str {
        match self {
            MWeightForm::Ks => "ks",
            MWeightForm::Pade => "pade",
        }
    }
}

/// An M weight given as `m = { form, k }`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MWeight {
    /// The form.
    pub form: MWeightForm,
    /// The gain k (finite, > 0).
    pub k: f64,
}

/// Why an `m = { form, k }` cannot be expanded.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MWeightError {
    /// k is not a finite number above 0.
    #[error("k = {0} must be finite and > 0 (the gain of the M weight)")]
    Gain(f64),
    /// The Padé form needs a delay to put the corner at.
    #[error(
        "form \"pade\" is k·(1 + (π/T)·s) with T = plant.delay, which is {0} s: use form \"ks\", or give m_num and m_den"
    )]
    NoDelay(f64),
    /// k·π/T is not a finite nonzero number.
    #[error(
        "form \"pade\": k·π/T = {k}·π/{delay} is not a finite nonzero number: give k and plant.delay of ordinary size"
    )]
    Range {
        /// The gain.
        k: f64,
        /// T, s.
        delay: f64,
    },
}

impl MWeight {
    /// `(m_num, m_den)` for a plant delay of `delay` s: `k·s` is `([k, 0],
    /// [1])`, `k·(1 + (π/T)·s)` is `([k·π/T, k], [1])` (highest power first).
    pub fn expand(&self, delay: f64) -> Result<(Poly, Poly), MWeightError> {
        if !(self.k.is_finite() && self.k > 0.0) {
            return Err(MWeightError::Gain(self.k));
        }
        let num = match self.form {
            MWeightForm::Ks => Poly::from_desc(&[self.k, 0.0]),
            MWeightForm::Pade => {
                if !(delay.is_finite() && delay > 0.0) {
                    return Err(MWeightError::NoDelay(delay));
                }
                let corner = self.k * PI / delay;
                if !(corner.is_finite() && corner != 0.0) {
                    return Err(MWeightError::Range { k: self.k, delay });
                }
                Poly::from_desc(&[corner, self.k])
            }
        };
        Ok((num, Poly::one()))
    }

    /// The same form with the gain multiplied by `scale`.
    pub fn scaled(&self, scale: f64) -> MWeight {
        MWeight {
            form: self.form,
            k: self.k * scale,
        }
    }

    /// The weight as a formula, `0.5·s` or `10·(1 + (π/3)·s)`.
    pub fn formula(&self, delay: f64) -> String {
        match self.form {
            MWeightForm::Ks => format!("{}·s", self.k),
            MWeightForm::Pade => format!("{}·(1 + (π/{delay})·s)", self.k),
        }
    }

    /// The line a design file holds, `m = { form = "ks", k = 0.5 }`.
    pub fn toml(&self) -> String {
        format!(
            "m = {{ form = \"{}\", k = {:?} }}",
            self.form.name(),
            self.k
        )
    }
}
