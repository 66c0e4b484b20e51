//! The paper's Smith design on a Cortex-M7: hinf generates the coefficient
//! blob of `designs/smith-k0.5.toml`, the firmware in `firmware/` embeds it and runs
//! under QEMU (mps2-an500, `-icount shift=0`), and its outputs must equal, bit for
//! bit, a host run of the same controller-core code (the shared
//! `firmware/src/scenario.rs`) on the same blob and inputs; the instructions per
//! Q31 Smith step must stay within the budget.
//!
//! Needs `qemu-system-arm` and the `thumbv7em-none-eabihf` target (`.ci/run`
//! installs both); without them the test fails and says what is missing.

// The sub-step kernels (delay line, clamp) are measured only on the firmware side.
#[allow(dead_code)]
#[path = "../../firmware/src/scenario.rs"]
mod scenario;

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::Duration;

use controller_core::CoefficientSet;
use controller_core::controller::Status;
use scenario::{STEPS, SmithRunF32, SmithRunQ31};
use wait_timeout::ChildExt;

/// The budget for one full Q31 Smith step (three sections, delay line,
/// saturation) on the M7, in instructions.
const Q31_SMITH_BUDGET_INSTRUCTIONS: f64 = 100.0;

/// The firmware's known kernel is exactly this many `nop`s (see `firmware/src/main.rs`).
const KNOWN_KERNEL_INSTRUCTIONS: f64 = 20.0;

/// Tolerance on the known kernel's measured cost: each of the two runs it is the
/// difference of is read to ±1 tick, spread over the run's steps.
const KNOWN_KERNEL_TOLERANCE_INSTRUCTIONS: f64 = 0.2;

/// Upper bound on the QEMU run (it takes well under a second); a hang fails the test.
const QEMU_TIMEOUT: Duration = Duration::from_secs(120);

/// The paper's Smith design (Figure 7), whose blob the firmware runs.
const DESIGN_FILE: &str = "smith-k0.5.toml";

/// The embedded target the firmware is built for.
const TARGET: &str = "thumbv7em-none-eabihf";

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the workspace root")
        .to_path_buf()
}

/// Fails with a clear message when a tool the test needs is missing.
fn require_tools() {
    let qemu = Command::new("qemu-system-arm").arg("--version").output();
    assert!(
        qemu.is_ok_and(|o| o.status.success()),
        "qemu-system-arm is not installed: `apt-get install -y qemu-system-arm` (.ci/run does this)"
    );
    let libdir = Command::new("rustc")
        .args(["--print", "target-libdir", "--target", TARGET])
        .output()
        .expect("rustc runs");
    let libdir = PathBuf::from(String::from_utf8_lossy(&libdir.stdout).trim());
    assert!(
        std::fs::read_dir(&libdir).is_ok_and(|mut d| d.next().is_some()),
        "the {TARGET} target is not installed: `rustup target add {TARGET}` (.ci/run does this)"
    );
}

/// Builds the firmware in its own workspace and target dir (no lock shared with the
/// outer build) with `blob` embedded, and returns the ELF's path.
fn build_firmware(blob: &Path) -> PathBuf {
    let dir = workspace_root().join("firmware");
    let target_dir = dir.join("target");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    // The firmware's .cargo/config.toml is read from its working directory; flags
    // meant for the host build must not leak into it.
    let out = Command::new(cargo)
        .current_dir(&dir)
        // Not --locked: the firmware's lock also pins controller-core's dependencies,
        // which may grow; cargo then adds them to firmware/Cargo.lock.
        .args(["build", "--release"])
        .env("CARGO_TARGET_DIR", &target_dir)
        .env("HINF_FIRMWARE_BLOB", blob)
        .env("HINF_FIRMWARE_EXACT_BLOB", exact_blob_path())
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("CARGO_BUILD_TARGET")
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "the firmware did not build:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let elf = target_dir.join(TARGET).join("release").join("firmware");
    assert!(elf.is_file(), "{} missing after the build", elf.display());
    elf
}

/// Boots the firmware on QEMU and returns what it printed through semihosting.
fn run_qemu(elf: &Path) -> String {
    let mut child = Command::new("qemu-system-arm")
        .args(["-machine", "mps2-an500", "-cpu", "cortex-m7", "-nographic"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .args(["-icount", "shift=0", "-kernel"])
        .arg(elf)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("qemu-system-arm starts");
    // Drain stdout on a thread so a full pipe cannot stall QEMU.
    let mut stdout = child.stdout.take().expect("stdout is piped");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        stdout.read_to_string(&mut s).map(|_| s)
    });
    let status = match child.wait_timeout(QEMU_TIMEOUT).expect("waiting for QEMU") {
        Some(status) => status,
        None => {
            child.kill().expect("killing the hung QEMU");
            child.wait().expect("reaping QEMU");
            panic!("QEMU did not finish within {QEMU_TIMEOUT:?}");
        }
    };
    let out = reader
        .join()
        .expect("reader thread")
        .expect("QEMU's output is UTF-8");
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        e.read_to_string(&mut err).ok();
    }
    assert!(
        status.success(),
        "the firmware failed ({status}):\n{out}\n{err}"
    );
    out
}

/// One `cost` line: ticks of a kernel over the run and of the empty step.
#[derive(Clone, Copy, Debug)]
struct Cost {
    ticks: u64,
    empty_ticks: u64,
    steps: u64,
}

/// What the firmware printed, parsed.
#[derive(Debug, Default)]
struct Report {
    /// Known instructions and the ticks they took.
    calibration: (u64, u64),
    /// Output sequences by name, as raw 32-bit patterns.
    outputs: BTreeMap<String, Vec<u32>>,
    costs: BTreeMap<String, Cost>,
    /// Status counters by run: (steps, saturated, rejected).
    status: BTreeMap<String, (u64, u64, u64)>,
    /// Other `key value…` lines (the blob), verbatim.
    lines: BTreeMap<String, String>,
}

impl Report {
    fn parse(text: &str) -> Report {
        let mut r = Report::default();
        let mut done = false;
        for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
            let fields: Vec<&str> = line.split_whitespace().collect();
            let kv = |key: &str| -> u64 {
                let prefix = format!("{key}=");
                fields
                    .iter()
                    .find_map(|f| f.strip_prefix(prefix.as_str()))
                    .unwrap_or_else(|| panic!("no {key}= in `{line}`"))
                    .parse()
                    .unwrap_or_else(|e| panic!("bad {key}= in `{line}`: {e}"))
            };
            match fields[0] {
                "calibration" => r.calibration = (kv("instructions"), kv("ticks")),
                "out" => {
                    let (name, k, bits) = (fields[1], fields[2], fields[3]);
                    let seq = r.outputs.entry(name.to_string()).or_default();
                    let k: usize = k.parse().expect("sample index");
                    assert_eq!(k, seq.len(), "out-of-order sample in `{line}`");
                    seq.push(u32::from_str_radix(bits, 16).expect("hex bits"));
                }
                "cost" => {
                    let cost = Cost {
                        ticks: kv("ticks"),
                        empty_ticks: kv("empty_ticks"),
                        steps: kv("steps"),
                    };
                    r.costs.insert(fields[1].to_string(), cost);
                }
                "status" => {
                    let counters = (kv("steps"), kv("saturated"), kv("rejected"));
                    r.status.insert(fields[1].to_string(), counters);
                }
                "error" => panic!("the firmware reported: {line}"),
                "done" => done = true,
                key => {
                    r.lines.insert(key.to_string(), fields[1..].join(" "));
                }
            }
        }
        assert!(done, "the firmware did not finish its report:\n{text}");
        r
    }

    /// Instructions per step of a kernel beyond the empty step (the harness loop,
    /// the call and the return cancel).
    fn instructions_per_step(&self, name: &str) -> f64 {
        let (instructions, ticks) = self.calibration;
        assert!(
            ticks > 0,
            "SysTick did not advance: is QEMU run with -icount shift=0?"
        );
        let c = self
            .costs
            .get(name)
            .unwrap_or_else(|| panic!("no cost line for {name}"));
        let net = c.ticks.saturating_sub(c.empty_ticks) as f64;
        net * instructions as f64 / ticks as f64 / c.steps as f64
    }
}

/// The coefficient blob the firmware and the host run both use.
fn blob() -> &'static [u8] {
    static BLOB: OnceLock<Vec<u8>> = OnceLock::new();
    BLOB.get_or_init(|| {
        let design = workspace_root().join("designs").join(DESIGN_FILE);
        hinf::deploy::generate(&design)
            .unwrap_or_else(|e| panic!("generating {}: {e}", design.display()))
            .blob
    })
}

/// The exact dead-time law's blob (fig5-k50's weights, Q31), which the firmware runs too.
fn exact_blob() -> &'static [u8] {
    static BLOB: OnceLock<Vec<u8>> = OnceLock::new();
    BLOB.get_or_init(|| {
        let path = workspace_root().join("designs").join("fig5-k50.toml");
        let design = hinf::design::Design::load(&path).expect("fig5-k50 loads");
        let k = hinf::exact::structure::exact_controller(&design.problem)
            .expect("the exact controller")
            .1;
        hinf::deploy::exact_law::generate(&design, &k)
            .expect("the exact law deploys")
            .blob
    })
}

fn exact_blob_path() -> PathBuf {
    let p = Path::new(env!("CARGO_TARGET_TMPDIR")).join("firmware-exact.blob");
    std::fs::write(&p, exact_blob()).expect("writing the exact blob");
    p
}

/// Builds and runs the firmware once for all tests in this file.
fn report() -> &'static Report {
    static REPORT: OnceLock<Report> = OnceLock::new();
    REPORT.get_or_init(|| {
        require_tools();
        let blob_path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("firmware-coefficients.blob");
        std::fs::write(&blob_path, blob()).expect("writing the blob");
        let elf = build_firmware(&blob_path);
        let report = Report::parse(&run_qemu(&elf));
        for name in report.costs.keys() {
            eprintln!(
                "{name}: {:.2} instructions a step",
                report.instructions_per_step(name)
            );
        }
        report
    })
}

#[test]
fn known_kernel_measures_its_instruction_count() {
    let measured = report().instructions_per_step("known");
    assert!(
        (measured - KNOWN_KERNEL_INSTRUCTIONS).abs() <= KNOWN_KERNEL_TOLERANCE_INSTRUCTIONS,
        "a {KNOWN_KERNEL_INSTRUCTIONS}-instruction kernel measured {measured:.3}"
    );
}

/// The blob handed to the firmware, decoded as the host runtime sees it.
fn host_set() -> CoefficientSet {
    CoefficientSet::from_blob(blob()).expect("the test's own blob decodes")
}

#[test]
fn firmware_runs_the_test_blob() {
    let hex: String = blob().iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(report().lines.get("blob"), Some(&hex));
}

/// Runs `step` over the inputs on the host.
fn host_run<T: Copy, U>(r: &[T], y: &[T], mut step: impl FnMut(T, T) -> U) -> Vec<U> {
    r.iter().zip(y).map(|(&r, &y)| step(r, y)).collect()
}

/// The firmware's output sequence `name` must equal the host's bit for bit.
fn assert_same_bits(name: &str, host: &[u32]) {
    let target = report()
        .outputs
        .get(name)
        .unwrap_or_else(|| panic!("the firmware printed no {name} outputs"));
    assert_eq!(target.len(), host.len(), "{name}: sample count");
    if let Some(k) = (0..host.len()).find(|&k| target[k] != host[k]) {
        panic!(
            "{name}: first difference at sample {k}: firmware {:08x}, host {:08x}",
            target[k], host[k]
        );
    }
}

/// The firmware's counters for run `name` must equal the host's.
fn assert_same_status(name: &str, host: Status) {
    let expected = (
        u64::from(host.steps),
        u64::from(host.saturated),
        u64::from(host.rejected),
    );
    assert_eq!(
        report().status.get(name),
        Some(&expected),
        "{name}: steps, saturated, rejected"
    );
}

fn q31_inputs(set: &CoefficientSet) -> ([i32; STEPS], [i32; STEPS]) {
    let (mut r, mut y) = ([0; STEPS], [0; STEPS]);
    scenario::inputs_q31(set, &mut r, &mut y);
    (r, y)
}

fn f32_inputs() -> ([f32; STEPS], [f32; STEPS]) {
    let (mut r, mut y) = ([0.0; STEPS], [0.0; STEPS]);
    scenario::inputs_f32(&mut r, &mut y);
    (r, y)
}

#[test]
fn one_q31_section_matches_host_bit_for_bit() {
    let set = host_set();
    let (r, y) = q31_inputs(&set);
    let mut run = scenario::SectionRun::new(&set);
    let host = host_run(&r, &y, |r, y| run.step(r, y) as u32);
    assert_same_bits("section_q31", &host);
}

#[test]
fn one_f32_section_matches_host_bit_for_bit() {
    let set = host_set();
    let (mut r, mut y) = ([0.0; STEPS], [0.0; STEPS]);
    scenario::finite_inputs_f32(&mut r, &mut y);
    let mut run = scenario::SectionRunF32::new(&set);
    let host = host_run(&r, &y, |r, y| run.step(r, y).to_bits());
    assert_same_bits("section_f32", &host);
}

#[test]
fn q31_smith_matches_host_bit_for_bit() {
    let set = host_set();
    let (r, y) = q31_inputs(&set);
    let mut run = SmithRunQ31::new(&set).expect("the design fits the scenario's predictor");
    let host = host_run(&r, &y, |r, y| run.step_signal(r, y) as u32);
    assert_same_bits("smith_q31", &host);
    assert_same_status("smith_q31", run.status());
}

#[test]
fn q31_smith_in_physical_units_matches_host_bit_for_bit() {
    let set = host_set();
    let (r, y) = f32_inputs();
    let mut run = SmithRunQ31::new(&set).expect("the design fits the scenario's predictor");
    let host = host_run(&r, &y, |r, y| run.step(r, y).to_bits());
    assert_same_bits("smith_q31_phys", &host);
    assert_same_status("smith_q31_phys", run.status());
}

/// The exact law on the M7 equals the host bit for bit; its instruction count is printed
/// beside the Smith step's (`cargo test --release -p integration-tests --test qemu --
/// --nocapture`).
#[test]
fn q31_exact_law_matches_host_bit_for_bit() {
    let set = CoefficientSet::from_blob(exact_blob()).expect("the exact blob decodes");
    let (r, y) = q31_inputs(&set);
    let mut run = scenario::ExactRunQ31::new(&set).expect("the exact law fits the scenario");
    let host = host_run(&r, &y, |r, y| run.step_signal(r, y) as u32);
    assert_same_bits("exact_q31", &host);
    assert_same_status("exact_q31", run.status());
}

#[test]
fn f32_smith_matches_host_bit_for_bit() {
    let set = host_set();
    let (r, y) = f32_inputs();
    let mut run = SmithRunF32::new(&set).expect("the design fits the scenario's predictor");
    let host = host_run(&r, &y, |r, y| run.step(r, y).to_bits());
    assert_same_bits("smith_f32", &host);
    assert_same_status("smith_f32", run.status());
}

/// The comparison is only worth something if the run goes through the law's
/// special cases: saturation and rejected samples.
#[test]
fn the_run_saturates_and_rejects_samples() {
    let set = host_set();
    let (r, y) = f32_inputs();
    let mut run = SmithRunF32::new(&set).expect("the design fits the scenario's predictor");
    host_run(&r, &y, |r, y| run.step(r, y));
    let status = run.status();
    assert!(
        status.saturated > 0,
        "the upset should saturate u: {status:?}"
    );
    assert_eq!(
        status.rejected as usize,
        scenario::BAD_SAMPLES.len(),
        "{status:?}"
    );
}

/// The budget. Measured 2026-12-13: 92.6 instructions a step (121 before the
/// specialised step was reworked). The straight path of `smith_q31` in the disassembly is 96
/// instructions, of which the empty step's 4 (call frame and return) cancel: 6 frame and
/// return, 3 dispatch (one compare of the delay lag against the state's capacity), 9 delay
/// line with the ŷ load (one masked read, one write, one index update), 3 Smith error
/// (`qsub`), 23 + 22 the two controller sections and 22 the model section (five `smlal`
/// started from the fed-back error, coefficient and history loads and stores, the
/// saturation test as one compare with a shifted operand and an untaken branch, the error's
/// mask; the first section of each cascade keeps its input history), 6 w + clamp (`qadd`,
/// one unsigned compare of v − u_min against the span, an untaken branch; clamping and
/// counting run out of line), 2 the step counter and u (one double-word store). The
/// saturated steps of the run add about 0.6 on average.
#[test]
fn q31_smith_step_within_the_instruction_budget() {
    let report = report();
    let step = report.instructions_per_step("smith_q31");
    let parts: Vec<String> = ["section_q31", "delay_line_q31", "clamp_q31"]
        .iter()
        .map(|n| format!("{n} {:.1}", report.instructions_per_step(n)))
        .collect();
    assert!(
        step <= Q31_SMITH_BUDGET_INSTRUCTIONS,
        "the Q31 Smith step takes {step:.1} instructions, over the budget of \
         {Q31_SMITH_BUDGET_INSTRUCTIONS} by {:.1} (parts, each with its own call: {})",
        step - Q31_SMITH_BUDGET_INSTRUCTIONS,
        parts.join(", ")
    );
}
