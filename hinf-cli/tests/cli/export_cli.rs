//! `hinf synth --export python|matlab`: scripts that run as they are, under
//! python-control 0.10 and GNU Octave's control package, and check
//! themselves against hinf (closed-loop poles, the equalizing cost at λ, the
//! Smith structure). Every design in `designs/` and five plants that are not
//! (first order with dead time in all three scenarios, an integrating plant
//! with a noise model, a lightly damped one with a second-order Padé model),
//! the M weights of the first four given by their form.
//!
//! Both tests need their tool and fail, saying how to install it, when it is
//! missing: `pip install 'control==0.10.*'`; `apt-get install -y octave
//! octave-control` (`.ci/run` installs both).

use crate::run_hinf::{hinf_in_package as hinf, scratch_dir};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Plants outside the repository, as a user writes them.
const OWN_DESIGNS: &[(&str, &str)] = &[
    (
        "fopdt-neglect",
        r#"name = "fopdt-neglect"
plant = { num = [1.5], den = [10.0, 1.0], delay = 4.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m = { form = "ks", k = 10.0 } }
design = { scenario = "neglect" }
"#,
    ),
    (
        "fopdt-pade",
        r#"name = "fopdt-pade"
plant = { num = [1.5], den = [10.0, 1.0], delay = 4.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m = { form = "pade", k = 1.0 } }
design = { scenario = "pade", pade_order = 2 }
"#,
    ),
    (
        "fopdt-smith",
        r#"name = "fopdt-smith"
plant = { num = [1.5], den = [10.0, 1.0], delay = 4.0 }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m = { form = "ks", k = 1.0 } }
design = { scenario = "smith", model_delay = 4.0, delay_bound = 1.0 }
"#,
    ),
    (
        "int-smith",
        r#"name = "int-smith"
plant = { num = [0.2], den = [1.0, 0.0], delay = 2.0 }
noise = { num = [1.0, 0.2] }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m = { form = "ks", k = 1.0 } }
design = { scenario = "smith", model_delay = 2.5, delay_bound = 0.5 }
"#,
    ),
    (
        "osc-pade",
        // C = s² + 1.4 s + 1 over the plant's A (the synthesis carries C·P over A·P).
        r#"name = "osc-pade"
plant = { num = [1.0], den = [1.0, 0.2, 1.0], delay = 1.0 }
noise = { num = [1.0, 1.4, 1.0] }
weights = { s_num = [1.0], s_den = [1.0, 0.0], m_num = [3.141592653589793, 1.0], m_den = [1.0] }
design = { scenario = "pade", pade_order = 2 }
"#,
    ),
];

/// Every design file the tests export: `designs/*.toml` and [`OWN_DESIGNS`]
/// written to `dir`.
fn design_files(dir: &Path) -> Vec<PathBuf> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs");
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        // Exact designs export another script (exact_export_cli).
        .filter(|p| {
            !std::fs::read_to_string(p)
                .unwrap()
                .contains("scenario = \"exact\"")
        })
        .collect();
    files.sort();
    assert!(files.len() >= 9, "the paper's designs: {files:?}");
    for (name, text) in OWN_DESIGNS {
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        files.push(p);
    }
    files
}

fn temp_dir(tag: &str) -> PathBuf {
    scratch_dir("export", tag)
}

/// The script of `file` for `tool`, written into `dir` under a name Octave
/// accepts for a script (letters, digits and `_`).
fn export(file: &Path, tool: &str, extra: &[&str], dir: &Path) -> PathBuf {
    let mut args = vec!["synth", file.to_str().unwrap(), "--export", tool];
    args.extend_from_slice(extra);
    let out = hinf(&args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stem: String = file
        .file_stem()
        .unwrap()
        .to_string_lossy()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let ext = if tool == "python" { "py" } else { "m" };
    let path = dir.join(format!(
        "x_{stem}{}.{ext}",
        extra.join("_").replace('-', "")
    ));
    std::fs::write(&path, out.stdout).unwrap();
    path
}

/// python3 with python-control 0.10, or a failure that says how to get it.
fn python() -> &'static str {
    let probe = Command::new("python3")
        .args([
            "-c",
            "import sys, control; sys.exit(0 if control.__version__.startswith('0.10') else 3)",
        ])
        .output();
    match probe {
        Ok(o) if o.status.success() => "python3",
        Ok(o) if o.status.code() == Some(3) => {
            panic!("python-control is not 0.10: pip install 'control==0.10.*'")
        }
        _ => panic!(
            "python3 with python-control 0.10 is missing: pip install 'control==0.10.*' (brings numpy and scipy)"
        ),
    }
}

/// octave-cli with the control package, or a failure that says how to get it.
fn octave() -> &'static str {
    let probe = Command::new("octave-cli")
        .args(["--no-gui", "--eval", "pkg load control"])
        .output();
    match probe {
        Ok(o) if o.status.success() => "octave-cli",
        _ => panic!(
            "GNU Octave with its control package is missing: apt-get install -y octave octave-control"
        ),
    }
}

/// How a script ended: its exit status and its two outputs.
struct Ran {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn run_script(tool: &str, script: &Path) -> Ran {
    let mut cmd = Command::new(tool);
    if tool == "octave-cli" {
        cmd.arg("--no-gui");
    }
    let out = cmd.arg(script).output().expect("run the script");
    Ran {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Runs each script given as `__main__` in this one interpreter (python-
/// control's import, scipy.signal, costs about 2.3 s of CPU a process on the
/// shared machine; each script still runs whole, as `python3 FILE` runs it)
/// and prints its exit status and outputs as JSON.
const PYTHON_DRIVER: &str = r#"
import contextlib, io, json, runpy, sys
results = []
for path in sys.argv[1:]:
    out, err, code = io.StringIO(), io.StringIO(), 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            runpy.run_path(path, run_name="__main__")
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        except Exception as e:
            code = 2
            err.write(repr(e))
    results.append({"code": code, "stdout": out.getvalue(), "stderr": err.getvalue()})
print(json.dumps(results))
"#;

/// Every script run by [`PYTHON_DRIVER`] in one python3.
fn run_python_scripts(py: &str, scripts: &[PathBuf]) -> Vec<Ran> {
    let out = Command::new(py)
        .arg("-c")
        .arg(PYTHON_DRIVER)
        .args(scripts)
        .output()
        .expect("run python3");
    assert!(
        out.status.success(),
        "the driver: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    v.into_iter()
        .map(|r| Ran {
            code: r["code"].as_i64().map(|c| c as i32),
            stdout: r["stdout"].as_str().unwrap().to_string(),
            stderr: r["stderr"].as_str().unwrap().to_string(),
        })
        .collect()
}

fn assert_passes(tool: &str, script: &Path) {
    assert_ran_and_passed(script, &run_script(tool, script));
}

fn assert_ran_and_passed(script: &Path, out: &Ran) {
    let stdout = &out.stdout;
    assert!(
        out.code == Some(0) && stdout.contains("all checks passed"),
        "{}: {:?}\n{stdout}\n{}",
        script.display(),
        out.code,
        out.stderr
    );
    for line in ["design loop: its", "equalizing:", "real loop, T1 ="] {
        assert!(
            stdout.contains(line),
            "{}: {line}\n{stdout}",
            script.display()
        );
    }
    if stdout.contains("(scenario smith)") {
        assert!(stdout.contains("Smith structure"), "{stdout}");
    }
}

/// The script with `from` replaced by `to` (once), written beside it.
fn tampered(script: &Path, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(script).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with(from))
        .unwrap_or_else(|| panic!("{from} in {}", script.display()));
    let tag: String = from.chars().filter(char::is_ascii_alphabetic).collect();
    let bad = script.with_file_name(format!(
        "bad_{tag}_{}",
        script.file_name().unwrap().to_string_lossy()
    ));
    std::fs::write(&bad, text.replacen(line, to, 1)).unwrap();
    bad
}

/// A tampered script failed its checks: exit status non-zero, `FAILED` and
/// `what` on stderr.
fn assert_failed(script: &Path, out: &Ran, what: &str) {
    assert!(
        out.code.is_some_and(|c| c != 0)
            && out.stderr.contains("FAILED")
            && out.stderr.contains(what),
        "{}: a tampered script must fail ({what}): {:?}\n{}",
        script.display(),
        out.code,
        out.stderr
    );
}

/// The tampered versions of a Smith script: λ off by 1e-4 (the cost is then
/// not flat at λ) and hinf's poles replaced by others of the same count.
fn tampered_pair(script: &Path, semicolon: &str) -> [(PathBuf, &'static str); 2] {
    let text = std::fs::read_to_string(script).unwrap();
    let lambda: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("LAMBDA = "))
        .unwrap()
        .trim_end_matches(';')
        .parse()
        .unwrap();
    [
        (
            tampered(
                script,
                "LAMBDA = ",
                &format!("LAMBDA = {:?}{semicolon}", lambda * (1.0 + 1e-4)),
            ),
            "not flat",
        ),
        (
            tampered(
                script,
                "SYNTH_POLES = ",
                &format!(
                    "SYNTH_POLES = [complex(-2.0, 0.0), complex(-2.3, 0.0), complex(-1.0, 0.0), complex(-1.1187, 1.0649), complex(-1.1187, -1.0649)]{semicolon}"
                ),
            ),
            "design loop poles",
        ),
    ]
}

#[test]
fn python_exports_run_under_python_control_and_check_themselves() {
    let py = python();
    let dir = temp_dir("python");
    let mut scripts: Vec<PathBuf> = design_files(&dir)
        .iter()
        .map(|f| export(f, "python", &[], &dir))
        .collect();
    // Any Padé order of the delays.
    let fig6 = Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/fig6-k10.toml");
    let smith = Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/smith-robust.toml");
    for order in ["1", "3", "9"] {
        scripts.push(export(&fig6, "python", &["--pade-order", order], &dir));
        scripts.push(export(&smith, "python", &["--pade-order", order], &dir));
    }
    let ran = run_python_scripts(py, &scripts);
    for (script, out) in scripts.iter().zip(&ran) {
        assert_ran_and_passed(script, out);
    }
    // One as a user runs it, in a process of its own.
    let own = export(&dir.join("fopdt-smith.toml"), "python", &[], &dir);
    assert_passes(py, &own);
    // The checks can fail.
    let script = export(&smith, "python", &[], &dir);
    let bad = tampered_pair(&script, "");
    let paths: Vec<PathBuf> = bad.iter().map(|(p, _)| p.clone()).collect();
    for ((path, what), out) in bad.iter().zip(run_python_scripts(py, &paths)) {
        assert_failed(path, &out, what);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn matlab_exports_run_under_octave_and_check_themselves() {
    let oct = octave();
    let dir = temp_dir("octave");
    for file in design_files(&dir) {
        let script = export(&file, "matlab", &[], &dir);
        assert_passes(oct, &script);
    }
    let smith = Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/smith-robust.toml");
    assert_passes(oct, &export(&smith, "matlab", &["--pade-order", "2"], &dir));
    let script = export(&smith, "matlab", &[], &dir);
    for (path, what) in tampered_pair(&script, ";") {
        assert_failed(&path, &run_script(oct, &path), what);
    }
    std::fs::remove_dir_all(&dir).ok();
}
