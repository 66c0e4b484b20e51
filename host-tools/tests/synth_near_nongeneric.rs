//! Near-non-generic designs (λ/λ_lo − 1 from 2e-8 to 3e-6) that used to
//! fail their own equalizing certificate with spreads of 1e-8…3e-7: Dc
//! then divides Cod only to ~1e-11 (μ(λ) is so steep near λ_lo that the
//! best double λ leaves μ − λ ≈ 1e-10·λ), and the least-squares quotient
//! moved the high-frequency cost. They come from the paper-like random
//! family of `synth_prop.rs` (deterministic runner, cases #11, #403, #738,
//! #1490, #846, #1285, #325, #982 of the first 2000, before the fix).

use host_tools::design::Design;
use host_tools::hinf::synthesize;

/// The designs, as `hinf synth` reads them.
const CASES: [&str; 8] = [
    r#"
name = "paper-like-11"

[plant]
num = [0.6797188821940571]
den = [1.0, 14.97183367162178, 82.70914862504846, 188.86751104500735, 125.78676956495168]
delay = 2.788704166263952

[noise]
num = [1.0, 7.90746270027754, 24.407149686147452, 36.69187528601445, 26.772624045815565, 7.574937028913359]

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [65.26198696013502, 80.19782829654974]
m_den = [1.0]

[design]
scenario = "pade"
pade_order = 1
delay_bound = 2.788704166263952
"#,
    r#"
name = "paper-like-403"

[plant]
num = [0.5048287674234886]
den = [1.0, 16.37651387727209, 114.84812042379636, 389.7887289258224, 578.8258183784478]
delay = 4.972059230863453

[noise]
num = [1.0, 5.403198126825469, 19.32623901541962, 31.57624184864499, 29.41852522138259, 7.424998960217792]

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [66.6546649647892, 29.77228913515174]
m_den = [1.0]

[design]
scenario = "pade"
pade_order = 1
delay_bound = 4.972059230863453
"#,
    r#"
name = "paper-like-738"

[plant]
num = [6.725723154732722, 14.508526825570241]
den = [1.0, 14.737123181367473, 84.74250603408825, 217.53345079887401, 215.98662579945164]
delay = 2.5059455760250837

[noise]
num = [1.0, 23.608031728710635, 241.2066154440286, 1358.7146893960744, 4438.00413994427, 7955.045927280119, 6098.549459868798]

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [92.86345891195866, 82.39533153118842]
m_den = [1.0]

[design]
scenario = "pade"
pade_order = 2
delay_bound = 2.5059455760250837
"#,
    r#"
name = "paper-like-1490"

[plant]
num = [2.386511518605741, 0.3009137606920709, -0.497216952400187]
den = [1.0, 13.971763626816518, 66.63769591957038, 107.35345746828425]
delay = 3.5892805484608807

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [219.4454347288555, 87.53299985623885]
m_den = [1.0]

[design]
scenario = "neglect"
delay_bound = 3.5892805484608807
"#,
    r#"
name = "paper-like-846"

[plant]
num = [6.583511806350816]
den = [1.0, 9.952765516663973, 32.8012260060364, 55.854871037367516, 100.30458266086856]
delay = 0.5870069575634288

[noise]
num = [1.0, 17.682292663858448, 127.7620973001679, 441.2065259958808, 620.5125986057748]

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [108.29423760721994, 81.6626429734997]
m_den = [1.0]

[design]
scenario = "neglect"
delay_bound = 0.5870069575634288
"#,
    r#"
name = "paper-like-1285"

[plant]
num = [8.161538882896238, 2.6998316256774135]
den = [1.0, 14.48432892856314, 72.900066148226, 140.982672428974, 67.9717624132936]
delay = 1.6148555098519903

[noise]
num = [1.0, 15.57666574131169, 97.49671854590687, 302.35142843399444, 437.4735169145327, 167.5260864105355]

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [64.35653179128471, 51.037098912548934]
m_den = [1.0]

[design]
scenario = "pade"
pade_order = 1
delay_bound = 1.6148555098519903
"#,
    r#"
name = "paper-like-325"

[plant]
num = [0.741511322796722, 3.155351382786485, -1.2500678146578723]
den = [1.0, 9.657603265016567, 44.79258793532871, 101.249176844009, 234.15332569588725]
delay = 3.1779551695120944

[noise]
num = [1.0, 10.198330798207117, 39.010735436069844, 85.12139266382236, 113.77156499852254]

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [90.34921449773238, 81.85963599043951]
m_den = [1.0]

[design]
scenario = "neglect"
delay_bound = 3.1779551695120944
"#,
    r#"
name = "paper-like-982"

[plant]
num = [2.044849537026329, 2.416804342434346]
den = [1.0, 13.659725724280431, 76.50266501591656, 197.75450735397789, 184.5190715985331]
delay = 3.875204290257239

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [381.03351064921776, 82.90023332645981]
m_den = [1.0]

[design]
scenario = "pade"
pade_order = 1
delay_bound = 3.875204290257239
"#,
];

/// How close to the non-generic case the family is: every case has
/// λ/λ_lo − 1 below this (so the test keeps covering that regime).
const NEAR_NONGENERIC: f64 = 1e-5;

/// The issue's flatness: sqrt(X) within 1e-8 of λ.
const FLAT: f64 = 1e-8;

#[test]
fn near_nongeneric_paper_like_designs_certify() {
    for text in CASES {
        let design = Design::from_toml_str(text).unwrap();
        let s = synthesize(&design).unwrap_or_else(|e| panic!("{}: {e}", design.name));
        assert!(s.generic, "{}", design.name);
        assert!(
            s.lambda / s.lambda_lo - 1.0 < NEAR_NONGENERIC,
            "{}: λ/λ_lo − 1 = {:e}",
            design.name,
            s.lambda / s.lambda_lo - 1.0
        );
        assert!(s.closed_loop_polynomial().is_hurwitz(), "{}", design.name);
        assert!(s.lambda_lo <= s.lambda && s.lambda <= s.lambda_hi);
        // Flat at λ off the certificate's grid and beyond its ends, where
        // the failures showed (high frequency).
        for i in 0..=120 {
            let w = 10f64.powf(-5.0 + 11.0 * i as f64 / 120.0);
            let x = s.cost_at(w);
            assert!(
                (x - s.lambda).abs() <= FLAT * s.lambda,
                "{}: sqrt X({w:.3e}) = {x} vs λ = {}",
                design.name,
                s.lambda
            );
        }
    }
}
