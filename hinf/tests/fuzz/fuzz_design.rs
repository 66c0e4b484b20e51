//! The design parser under arbitrary TOML-ish text and under mutations of the shipped design
//! files: never a panic; an error is one non-empty line; an accepted design round-trips
//! through `to_toml` (the same design back, and `to_toml` a fixed point).

use hinf::design::Design;
use hinf::design::builtin::DESIGN_FILES;
use proptest::prelude::*;

use crate::config;

/// Every key the schema knows, and a few it does not.
const KEYS: &[&str] = &[
    "name",
    "num",
    "den",
    "delay",
    "s_num",
    "s_den",
    "m_num",
    "m_den",
    "m",
    "form",
    "k",
    "scenario",
    "pade_order",
    "model_delay",
    "delay_bound",
    "ts",
    "method",
    "prewarp",
    "format",
    "u_min",
    "u_max",
    "t_end",
    "dt",
    "reference",
    "load_step",
    "load_time",
    "noise_std",
    "seed",
    "unknown",
    "plant.num",
    "\"quoted key\"",
];

/// Every table the schema knows, and a few it does not.
const TABLES: &[&str] = &[
    "plant",
    "noise",
    "weights",
    "design",
    "discrete",
    "runtime",
    "sim",
    "extra",
    "plant.sub",
];

/// Numbers as TOML writes them, with the edge cases the validation must refuse or bound.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-1e3f64..1e3).prop_map(|x| format!("{x:?}")),
        2 => (-20i64..20).prop_map(|x| x.to_string()),
        1 => any::<f64>().prop_map(|x| format!("{x:?}").replace("NaN", "nan")),
        1 => any::<i64>().prop_map(|x| x.to_string()),
        1 => prop::sample::select(vec![
            "nan", "+nan", "-nan", "inf", "+inf", "-inf", "0", "-0.0", "0.0", "1e300", "-1e300",
            "1e-300", "5e-324", "1.7976931348623157e308", "9223372036854775807",
            "-9223372036854775808", "1e50", "1e10", "0x10", "0o7", "0b1", "1_000", "3.",
            ".5", "1e", "12", "13", "100001",
        ])
        .prop_map(str::to_string),
    ]
}

/// A TOML-ish value: numbers, strings (the schema's words among them), arrays, tables,
/// booleans, dates, garbage.
fn value() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        4 => number(),
        2 => prop::sample::select(vec![
            "\"neglect\"", "\"pade\"", "\"smith\"", "\"tustin\"", "\"zoh\"", "\"matched\"",
            "\"f32\"", "\"f64\"", "\"q31\"", "\"ks\"", "\"\"", "\"../escaped\"", "\"a\\nb\"",
            "\"smith-k0.5\"", "'literal'", "\"\"\"multi\nline\"\"\"", "true", "false",
            "1979-05-27T07:32:00Z", "{}", "[]",
        ])
        .prop_map(str::to_string),
        1 => "\"[^\"\\\\]{0,12}\"",
        1 => "[ -~]{0,10}",
    ];
    leaf.prop_recursive(2, 24, 8, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..8).prop_map(|v| format!("[{}]", v.join(", "))),
            prop::collection::vec((prop::sample::select(KEYS), inner), 0..3).prop_map(|v| {
                let kv: Vec<String> = v.iter().map(|(k, x)| format!("{k} = {x}")).collect();
                format!("{{ {} }}", kv.join(", "))
            }),
        ]
    })
}

/// One line of a TOML-ish file.
fn line() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (prop::sample::select(KEYS), value()).prop_map(|(k, v)| format!("{k} = {v}")),
        2 => prop::sample::select(TABLES).prop_map(|t| format!("[{t}]")),
        1 => prop::sample::select(TABLES).prop_map(|t| format!("[[{t}]]")),
        1 => "# [ -~]{0,20}",
        1 => "[ -~]{0,30}",
        1 => any::<String>(),
    ]
}

/// A file of such lines, usually with a `name` and the required tables somewhere.
fn toml_ish() -> impl Strategy<Value = String> {
    prop::collection::vec(line(), 0..40).prop_map(|lines| lines.join("\n"))
}

/// An edit of a valid design file.
#[derive(Clone, Debug)]
enum Edit {
    /// The value of the line's key (if it has one) replaced.
    Value(usize, String),
    Delete(usize),
    Duplicate(usize),
    Insert(usize, String),
    Swap(usize, usize),
    /// Text inserted at a byte offset (moved to a char boundary).
    Splice(usize, String),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        6 => (any::<usize>(), value()).prop_map(|(i, v)| Edit::Value(i, v)),
        1 => any::<usize>().prop_map(Edit::Delete),
        1 => any::<usize>().prop_map(Edit::Duplicate),
        1 => (any::<usize>(), line()).prop_map(|(i, l)| Edit::Insert(i, l)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(i, j)| Edit::Swap(i, j)),
        1 => (any::<usize>(), prop_oneof!["[ -~]{1,4}", any::<String>(), Just("\n".to_string()), Just("\u{0}".to_string())])
            .prop_map(|(i, s)| Edit::Splice(i, s)),
        1 => any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for e in edits {
        let n = lines.len().max(1);
        match e {
            Edit::Value(i, v) => {
                if let Some(l) = lines.get_mut(i % n)
                    && let Some(eq) = l.find('=')
                {
                    *l = format!("{}= {v}", &l[..eq]);
                }
            }
            Edit::Delete(i) => {
                if !lines.is_empty() {
                    lines.remove(i % n);
                }
            }
            Edit::Duplicate(i) => {
                if let Some(l) = lines.get(i % n).cloned() {
                    lines.insert(i % n, l);
                }
            }
            Edit::Insert(i, l) => lines.insert(i % (lines.len() + 1), l.clone()),
            Edit::Swap(i, j) => {
                if !lines.is_empty() {
                    lines.swap(i % n, j % n);
                }
            }
            Edit::Splice(at, s) => {
                let mut t = lines.join("\n");
                let mut at = at % (t.len() + 1);
                while !t.is_char_boundary(at) {
                    at -= 1;
                }
                t.insert_str(at, s);
                lines = t.lines().map(str::to_string).collect();
            }
            Edit::Truncate(at) => {
                let mut t = lines.join("\n");
                let mut at = at % (t.len() + 1);
                while !t.is_char_boundary(at) {
                    at -= 1;
                }
                t.truncate(at);
                lines = t.lines().map(str::to_string).collect();
            }
        }
    }
    lines.join("\n")
}

/// The design file with its M weight as `m = { form, k }` (`pade` for the
/// Padé designs, `ks` for the others, k = the last coefficient of `m_num`
/// or its first for k·s), so that the mutations reach the form's parsing too.
fn with_m_form(text: &str) -> String {
    let d = Design::from_toml_str(text).expect("a shipped design parses");
    let num = d.problem.weights.m_num.to_desc();
    let form = if num.len() == 2 && num[1] != 0.0 {
        format!("m = {{ form = \"pade\", k = {:?} }}", num[1])
    } else {
        format!("m = {{ form = \"ks\", k = {:?} }}", num[0])
    };
    text.lines()
        .filter(|l| !l.starts_with("m_num") && !l.starts_with("m_den"))
        .map(|l| {
            if l.starts_with("s_den") {
                format!("{l}\n{form}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The property for any text: no panic (proptest reports one as a failure), a one-line
/// error, or a design that round-trips. Returns whether the text was accepted.
fn check(text: &str) -> Result<bool, TestCaseError> {
    match Design::from_toml_str(text) {
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(!msg.is_empty(), "empty error for {text:?}");
            prop_assert!(!msg.contains('\n'), "multi-line error {msg:?}");
            Ok(false)
        }
        Ok(d) => {
            let written = d.to_toml();
            let back = Design::from_toml_str(&written);
            prop_assert!(
                back.is_ok(),
                "to_toml of an accepted design is refused: {:?}\n{written}",
                back.err().map(|e| e.to_string())
            );
            let back = back.unwrap();
            prop_assert_eq!(&back, &d, "{}", written);
            prop_assert_eq!(back.to_toml(), written);
            Ok(true)
        }
    }
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn fuzz_design_arbitrary_text(text in toml_ish()) {
        check(&text)?;
    }

    #[test]
    fn fuzz_design_arbitrary_unicode(text in any::<String>()) {
        check(&text)?;
    }

    #[test]
    fn fuzz_design_mutated_shorthand_files(
        which in 0..DESIGN_FILES.len(),
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        check(&apply(&with_m_form(DESIGN_FILES[which].1), &edits))?;
    }

    #[test]
    fn fuzz_design_mutated_files(
        which in 0..DESIGN_FILES.len(),
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        check(&apply(DESIGN_FILES[which].1, &edits))?;
    }
}

/// The mutations reach the validation and the round trip, not only the TOML syntax check:
/// a fixed-seed sample of them is accepted often enough.
#[test]
fn fuzz_design_mutations_are_often_accepted() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = (0..DESIGN_FILES.len(), prop::collection::vec(edit(), 1..6));
    let n = 500;
    let mut accepted = 0;
    for _ in 0..n {
        let (which, edits) = strategy.new_tree(&mut runner).unwrap().current();
        if check(&apply(DESIGN_FILES[which].1, &edits)).unwrap() {
            accepted += 1;
        }
    }
    eprintln!("{accepted} of {n} mutated design files accepted");
    assert!(accepted >= n / 10, "only {accepted} of {n} accepted");
}

/// Names with characters TOML must escape (control characters, non-ASCII) are
/// refused at parse time with the name rule (issue 13 item 3): `to_toml` would
/// otherwise write them with escapes TOML does not read.
#[test]
fn design_names_with_control_characters_are_refused() {
    let base = DESIGN_FILES[0].1;
    let line = base.lines().find(|l| l.starts_with("name")).unwrap();
    for escaped in [
        "\\u0000",
        "\\u001b",
        "\\u007f",
        "\\u0001",
        "\\U000113BB",
        "\\t",
        "é",
    ] {
        let text = base.replace(line, &format!("name = \"x{escaped}y\""));
        let e = Design::from_toml_str(&text).expect_err("a name outside the alphabet");
        assert!(e.to_string().contains("name"), "x{escaped}y: {e}");
    }
}
