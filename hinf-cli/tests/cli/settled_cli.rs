//! Step metrics of a response cut short are flagged: `simulate` and
//! `analyze` with a `[sim] t_end` shorter than the settling say
//! `settled: false` and print a note naming the fix.

use crate::run_hinf::stdout;

/// smith-k0.5 with `[sim] t_end` seconds (its step settles in 18.9 s).
fn with_t_end(t_end: f64) -> std::path::PathBuf {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../designs/smith-k0.5.toml"
    ))
    .unwrap();
    let p = std::env::temp_dir().join(format!("hinf-settled-{}-{t_end}.toml", std::process::id()));
    std::fs::write(&p, format!("{text}\n[sim]\nt_end = {t_end:?}\n")).unwrap();
    p
}

#[test]
fn a_simulation_shorter_than_the_settling_is_flagged() {
    let short = with_t_end(10.0);
    let file = short.to_str().unwrap();
    for args in [vec!["simulate", file], vec!["analyze", file]] {
        let text = stdout(&args);
        assert!(
            text.contains("not settled") && text.contains("t = 10 s") && text.contains("t_end"),
            "{args:?}: {text}"
        );
    }
    let v: serde_json::Value =
        serde_json::from_str(&stdout(&["simulate", file, "--json"])).unwrap();
    assert_eq!(v["step"]["settled"], false, "{v}");
    assert!(v["step"]["settling_time_2pct"].is_null());
    assert!(
        v["problems"][0].as_str().unwrap().contains("not settled"),
        "{v}"
    );
    let a: serde_json::Value = serde_json::from_str(&stdout(&["analyze", file, "--json"])).unwrap();
    assert_eq!(a["step"]["settled"], false, "{a}");
    // The default 60 s settles: no note.
    let long = with_t_end(60.0);
    let file = long.to_str().unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&stdout(&["simulate", file, "--json"])).unwrap();
    assert_eq!(v["step"]["settled"], true, "{v}");
    assert_eq!(v["problems"], serde_json::json!([]));
    assert!(!stdout(&["simulate", file]).contains("not settled"));
    assert!(!stdout(&["analyze", file]).contains("not settled"));
    let _ = std::fs::remove_file(short);
    let _ = std::fs::remove_file(long);
}
