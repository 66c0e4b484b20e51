//! Wide-range random designs (cases #106, #123, #124, #156 of the seeded
//! `scan` in `synth_prop.rs`, `SCAN_RANGES=wide`) that failed their own
//! equalizing certificate with spreads of 1e-8…1e-7 while the equalized
//! numerator was flat to 1e-10: Con/Dc and Cod/Dc, divided separately,
//! broke the closed-loop identity A·Aq·Cod + B·Ar·Con = C·u* by ~1e-11,
//! and at costs λ of 1e2…1e4 the closed loop cancels by about λ. They
//! certify once the quotients are corrected back onto the identity.

use host_tools::design::Design;
use host_tools::hinf::synthesize;

/// The designs, as `hinf synth` reads them.
const CASES: [&str; 4] = [
    r#"
name = "wide-106"

[plant]
num = [6.2345396353699805, -28.992517822271925]
den = [1.0, 8.272331053902432, 19.70668569926365, 10.308090612717587]
delay = 8.360158778671723

[noise]
num = [1.0, 19.840681217022965, 178.90403841280875, 959.7208498036721, 3365.7340944502916, 7989.555968940456, 12814.500761564525, 13366.434623712097, 8244.339611779877, 2319.999970478074]

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [635.6490577383041, 0.0]
m_den = [1.0]

[design]
scenario = "pade"
pade_order = 6
delay_bound = 8.360158778671723
"#,
    r#"
name = "wide-123"

[plant]
num = [1.9537374299187678, 1.0279297125975129, -19.958845285133275, -6.866654200242761]
den = [1.0, 12.792263749213433, 56.07437137706975, 83.92153171891789]
delay = 5.509414990654285

[noise]
num = [1.0, 25.774126332317476, 295.6116088182745, 1982.9585277352035, 8559.946260593433, 24471.5489554717, 45344.79860948168, 49611.92930706783, 24245.219988944587]

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [141.28955720829347, 300.8406373188551]
m_den = [1.0]

[design]
scenario = "pade"
pade_order = 5
delay_bound = 5.509414990654285
"#,
    r#"
name = "wide-124"

[plant]
num = [9.011967910102094]
den = [1.0, 10.360901072205033, 34.99542149473108, 38.17680620950336]
delay = 6.058742521894501

[noise]
num = [1.0, 26.299192255244186, 309.60084813819935, 2126.743353376512, 9360.543549643222, 27354.5245267129, 53018.5158243879, 64311.23500658757, 38485.86870995834]

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [166.53608706503195, 35.11068685242512]
m_den = [1.0]

[design]
scenario = "pade"
pade_order = 5
delay_bound = 6.058742521894501
"#,
    r#"
name = "wide-156"

[plant]
num = [1.3786115336689917, -12.02916642501901, 33.84553496010982, -30.942166451270978]
den = [1.0, 9.508067998273349, 33.37332489682163, 51.051911920452795, 28.55311540665682]
delay = 7.130430845003875

[noise]
num = [1.0, 14.279347544077119, 100.00120694030056, 451.9260328941356, 1434.1790111760736, 3326.1475284628395, 5645.741172498516, 6733.563220713164, 5427.775547897685, 2489.213295103828]

[weights]
s_num = [1.0]
s_den = [1.0, 0.0]
m_num = [546.4395516739141, 0.0]
m_den = [1.0]

[design]
scenario = "pade"
pade_order = 5
delay_bound = 7.130430845003875
"#,
];

/// The issue's flatness: sqrt(X) within 1e-8 of λ.
const FLAT: f64 = 1e-8;

#[test]
fn wide_designs_with_large_cost_certify() {
    for text in CASES {
        let design = Design::from_toml_str(text).unwrap();
        let s = synthesize(&design).unwrap_or_else(|e| panic!("{}: {e}", design.name));
        assert!(s.generic, "{}", design.name);
        assert!(s.closed_loop_polynomial().is_hurwitz(), "{}", design.name);
        assert!(s.lambda_lo <= s.lambda && s.lambda <= s.lambda_hi);
        // Flat at λ off the certificate's grid and beyond its ends.
        for i in 0..=130 {
            let w = 10f64.powf(-5.0 + 11.0 * i as f64 / 130.0);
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
