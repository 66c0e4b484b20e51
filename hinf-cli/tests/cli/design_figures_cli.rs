//! `hinf figures FILE... --out DIR` through the binary: the files named from
//! the designs' names, CSVs whose rows have the header's columns, SVGs that
//! parse as XML with drawn lines, and the numbers of the real loop.

use std::path::{Path, PathBuf};

use crate::run_hinf::hinf;
use num_complex::Complex64;

/// The figures of one design, by stem suffix.
const FIGURES: [&str; 5] = ["bode", "sensitivities", "certificates", "nyquist", "step"];

/// A second-order lag with delay, designed with a second-order Padé model,
/// in a file whose name is not the design's.
const LAG2_PADE: &str = r#"
name = "lag2-pade"
plant = { num = [1.0], den = [10.0, 7.0, 1.0], delay = 2.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 1.0], m_den = [1.0] }
design = { scenario = "pade", pade_order = 2 }
discrete = { ts = 0.05 }
"#;

/// A lightly damped resonance with delay, the delay neglected in the design.
const OSC_NEGLECT: &str = r#"
name = "osc-neglect"
plant = { num = [1.0], den = [1.0, 0.2, 1.0], delay = 1.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [1.0, 0.0], m_den = [1.0] }
design = { scenario = "neglect", delay_bound = 1.0 }
discrete = { ts = 0.02 }
"#;

/// Two evaluations of the same expression (the binary's, this test's) agree to this.
const SAME_VALUE: f64 = 1e-9;

fn temp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hinf-design-figures-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The CSV's header fields and rows: every row has the header's column count.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    // Fields are plain numbers or quoted labels ("" for a quote inside).
    let split = |l: &str| -> Vec<String> {
        let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
        let mut chars = l.chars().peekable();
        while let Some(c) = chars.next() {
            match (c, quoted) {
                ('"', true) if chars.peek() == Some(&'"') => {
                    field.push('"');
                    chars.next();
                }
                ('"', _) => quoted = !quoted,
                (',', false) => fields.push(std::mem::take(&mut field)),
                _ => field.push(c),
            }
        }
        fields.push(field);
        fields
    };
    let mut lines = text.lines();
    let header = split(lines.next().unwrap());
    let rows: Vec<Vec<String>> = lines.map(split).collect();
    assert!(!rows.is_empty(), "{}: no rows", path.display());
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{}: {r:?}", path.display());
    }
    (header, rows)
}

/// The SVG parses as XML and draws at least one line with points.
fn check_svg(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let doc =
        roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    let drawn = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline") || n.has_tag_name("path"))
        .filter(|n| {
            let pts = n.attribute("points").or(n.attribute("d")).unwrap_or("");
            pts.split_whitespace().count() >= 2
        })
        .count();
    assert!(drawn > 0, "{}: no drawn line", path.display());
}

fn number(s: &str) -> f64 {
    s.parse().unwrap_or_else(|_| panic!("not a number: {s}"))
}

#[test]
fn figures_of_design_files_are_named_from_the_design_and_well_formed() {
    let dir = temp("files");
    let input = dir.join("input-file.toml");
    std::fs::write(&input, LAG2_PADE).unwrap();
    let osc = dir.join("another.toml");
    std::fs::write(&osc, OSC_NEGLECT).unwrap();
    let out = dir.join("out");
    let o = hinf(&[
        "figures",
        input.to_str().unwrap(),
        osc.to_str().unwrap(),
        "designs/smith-k0.5.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let printed = String::from_utf8(o.stdout).unwrap();
    for name in ["lag2-pade", "osc-neglect", "smith-k0.5"] {
        for fig in FIGURES {
            for ext in ["svg", "csv"] {
                let p = out.join(format!("{name}-{fig}.{ext}"));
                assert!(p.exists(), "{} missing", p.display());
                assert!(printed.contains(&p.display().to_string()));
            }
            check_svg(&out.join(format!("{name}-{fig}.svg")));
            csv(&out.join(format!("{name}-{fig}.csv")));
        }
    }
    // Nothing is named after the input file.
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        names
            .iter()
            .all(|n| !n.contains("input-file") && !n.contains("another")),
        "{names:?}"
    );
    assert_eq!(names.len(), 3 * FIGURES.len() * 2);

    // The columns are what the headers say.
    let (h, rows) = csv(&out.join("lag2-pade-bode.csv"));
    assert_eq!(
        h,
        [
            "frequency ω (rad/s)",
            "|L|",
            "1",
            "arg L (degrees)",
            "−180°"
        ]
    );
    let (nh, nrows) = csv(&out.join("lag2-pade-nyquist.csv"));
    assert_eq!(nh, ["omega", "re", "im"]);
    assert_eq!(rows.len(), nrows.len());
    for (b, n) in rows.iter().zip(&nrows) {
        // The Bode |L| and phase are the Nyquist curve's modulus and argument.
        assert_eq!(number(&b[0]), number(&n[0]));
        let l = Complex64::new(number(&n[1]), number(&n[2]));
        assert!((number(&b[1]) - l.norm()).abs() <= SAME_VALUE * l.norm());
        let wrapped = (number(&b[3]).to_radians() - l.arg()).rem_euclid(std::f64::consts::TAU);
        assert!(
            wrapped.min(std::f64::consts::TAU - wrapped) < 1e-6,
            "{b:?} vs {l}"
        );
    }
    let (sh, srows) = csv(&out.join("lag2-pade-sensitivities.csv"));
    assert_eq!(sh, ["frequency ω (rad/s)", "|S|", "|T|", "|M| = |K·S|"]);
    for (s, n) in srows.iter().zip(&nrows) {
        let l = Complex64::new(number(&n[1]), number(&n[2]));
        let sens = (1.0 / (1.0 + l)).norm();
        assert!((number(&s[1]) - sens).abs() <= SAME_VALUE * sens, "{s:?}");
        let t = (l / (1.0 + l)).norm();
        assert!(
            (number(&s[2]) - t).abs() <= SAME_VALUE * t.max(1e-12),
            "{s:?}"
        );
    }
    // The Padé design has four certificate curves (paper, tight, both lines) and 1.
    let (ch, _) = csv(&out.join("lag2-pade-certificates.csv"));
    assert_eq!(ch.len(), 6, "{ch:?}");
    assert_eq!(ch.last().unwrap(), "1");
    // The step CSV has both runs.
    let (_, step) = csv(&out.join("smith-k0.5-step.csv"));
    assert!(step.iter().any(|r| r[0].starts_with("continuous")));
    assert!(step.iter().any(|r| r[0].starts_with("deployed")));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn figures_of_a_bad_file_exit_2_and_write_nothing() {
    let dir = temp("bad");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, LAG2_PADE.replace("delay = 2.0", "delay = -2.0")).unwrap();
    let out = dir.join("out");
    let o = hinf(&[
        "figures",
        "designs/fig5-k50.toml",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        !out.exists(),
        "nothing is written before every file is read"
    );
    std::fs::remove_dir_all(dir).ok();
}
