//! The loop across hosts on one machine (`hinf run --link zenoh`): two
//! iceoryx2 domains with no shared memory between them, one
//! `hinf-link-tunnel` per domain, zenoh on 127.0.0.1.
//!
//! - Lockstep across the link equals the local lockstep run bit for bit.
//! - Our processes open the services a tunnel created (it mirrors a
//!   remote service with the domain's defaults before our process exists).
//! - Realtime at the paper's 20 Hz: every sample is accounted for (answered
//!   or given the safe actuation, counted), and the extra loop delay the
//!   plant applied on arrival is compared with the design's delay margin.
//!
//! The tunnel binary is built by `hinf-link/` (its own workspace) into this
//! workspace's target directory (`.ci/run`). Without it the tests say how
//! to build it and pass; with `HINF_REQUIRE_LINK=1` (CI) they fail.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use hinf_loop::args::{ControllerArgs, Law, PlantArgs};
use hinf_loop::launch::Launch;
use hinf_loop::link::{Domains, Side, TUNNEL_BRIDGED, Tunnels};
use hinf_loop::mode::Mode;
use hinf_loop::run_id::RunId;
use hinf_wire::domain::{Domain, RootSource, effective_uid};
use hinf_wire::iceoryx2::prelude::*;
use integration_tests::{Proc, bin, read_run_json, scratch_dir, unique_run_id, workspace_root};

/// The paper's Smith design (a Q31 law, a 3 s plant delay: a real closed loop).
const DESIGN: &str = "smith-k0.5";

/// Samples of the direct process test (enough for several round trips
/// through both tunnels; the records are not what it checks).
const DIRECT_STEPS: u64 = 40;

/// Bounds a hang of a process or a tunnel (not a synchronisation: each wait
/// returns at the line it waits for).
const GUARD: Duration = Duration::from_secs(60);

/// Set to 1 (CI does) and a missing tunnel binary fails the tests.
const REQUIRE_ENV: &str = "HINF_REQUIRE_LINK";

/// Whether the tunnel binary is there; when not, how to build it (a failure
/// under [`REQUIRE_ENV`]).
pub(crate) fn link_ready() -> bool {
    let missing = match hinf_loop::link::tunnel_binary() {
        Ok(_) => return true,
        Err(e) => format!(
            "{e}: build it with `CARGO_TARGET_DIR=$PWD/target cargo build --release --manifest-path hinf-link/Cargo.toml`"
        ),
    };
    if std::env::var(REQUIRE_ENV).is_ok_and(|v| v == "1") {
        panic!("{REQUIRE_ENV}=1 and {missing}");
    }
    eprintln!("SKIPPED (the link test needs the tunnel): {missing}");
    false
}

fn design() -> String {
    workspace_root()
        .join("designs")
        .join(format!("{DESIGN}.toml"))
        .display()
        .to_string()
}

fn hinf_run(run_id: &str, out: &Path, extra: &[&str]) {
    let o = Command::new(bin("hinf"))
        .args(["run", &design(), "--json"])
        .args(["--run-id", run_id, "--out", &out.display().to_string()])
        .args(extra)
        .output()
        .expect("run hinf");
    assert!(
        o.status.success(),
        "hinf run {extra:?}: {}\n{}",
        String::from_utf8_lossy(&o.stderr),
        String::from_utf8_lossy(&o.stdout)
    );
}

#[test]
fn lockstep_across_the_zenoh_link_equals_the_local_lockstep_run_bit_for_bit() {
    if !link_ready() {
        return;
    }
    let local_id = unique_run_id("link-local");
    let link_id = unique_run_id("link-zenoh");
    let dir = scratch_dir(&link_id);
    let (local_out, link_out) = (dir.join("local"), dir.join("link"));
    hinf_run(&local_id, &local_out, &["--mode", "lockstep"]);
    hinf_run(
        &link_id,
        &link_out,
        &["--mode", "lockstep", "--link", "zenoh"],
    );

    let local = hinf_loop::records::read(&local_out.join("run.csv")).unwrap();
    let link = hinf_loop::records::read(&link_out.join("run.csv")).unwrap();
    assert!(!local.is_empty());
    assert_eq!(local.len(), link.len(), "rows");
    for (a, b) in local.iter().zip(&link) {
        assert_eq!(a.k, b.k);
        for (what, x, y) in [
            ("t", a.t, b.t),
            ("r", a.r, b.r),
            ("y", a.y, b.y),
            ("u", a.u, b.u),
        ] {
            assert_eq!(
                x.to_bits(),
                y.to_bits(),
                "{what}[{}]: {x} local, {y} across the link",
                a.k
            );
        }
    }

    let report = read_run_json(&link_out);
    assert!(report.contiguous, "{:?}", report.problems);
    assert_eq!(report.lost, 0);
    let l = report.link.expect("run.json has `link` for --link");
    let rtt = l.round_trip.expect("the link's round trip");
    assert!(rtt.samples > 0 && rtt.p50_us > 0.0 && rtt.max_us >= rtt.p99_us);
    assert!(l.endpoint.starts_with("tcp/127.0.0.1:"), "{}", l.endpoint);
    assert_ne!(l.plant_root, l.controller_root);
    // Each tunnel bridged the run's three pub/sub services.
    let run: RunId = link_id.parse().unwrap();
    for (side, bridged) in ["plant", "controller"].iter().zip(&l.bridged) {
        for s in ["y", "u", "hello"] {
            let want = format!("{}(pubsub)", run.service(s));
            assert!(bridged.contains(&want), "{side}'s tunnel: {bridged:?}");
        }
    }
    // The domains were per run and are gone with it.
    assert!(!l.plant_root.exists() && !l.controller_root.exists());
    // The local run has no link section.
    assert!(read_run_json(&local_out).link.is_none());
    std::fs::remove_dir_all(&dir).ok();
}

/// The controller runs first: its tunnel exports its services and the
/// plant's tunnel mirrors them into the plant's (still empty) domain with
/// that domain's defaults. plant-sim then opens what the tunnel created and
/// the loop runs to the end.
#[test]
fn the_processes_open_the_services_a_tunnel_created() {
    if !link_ready() {
        return;
    }
    let run_id = unique_run_id("link-open");
    let run: RunId = run_id.parse().unwrap();
    let dir = scratch_dir(&run_id);
    let domains = Domains::create(&run).unwrap();
    let mut tunnels = Tunnels::start(&run, &domains).unwrap_or_else(|e| panic!("{e}"));

    let blob = dir.join("controller.bin");
    let d = hinf::design::Design::load(Path::new(&design())).unwrap();
    std::fs::write(&blob, hinf::deploy::generate_design(&d).unwrap().blob).unwrap();
    let mut ctl_args = ControllerArgs::new(Law::Blob(blob), run.clone());
    ctl_args.relayed = true;
    let root = |side| domains.root(side).display().to_string();
    let mut controller = Proc::launch(
        Launch::new(
            "controller-node",
            bin("controller-node"),
            ctl_args.to_args(),
        )
        .with_env(hinf_loop::link::ROOT_ENV, root(Side::Controller)),
    );
    controller.event("ready", GUARD);

    // The plant's tunnel mirrors u and hello (the controller's) into the plant's domain.
    let wanted = [run.service("u"), run.service("hello")].map(|s| format!("{s}(pubsub)"));
    tunnels
        .plant
        .wait_line("the mirrors of u and hello", GUARD, |l| {
            l.strip_prefix(TUNNEL_BRIDGED).is_some_and(|rest| {
                let words: Vec<&str> = rest.split_whitespace().collect();
                wanted.iter().all(|w| words.contains(&w.as_str()))
            })
        })
        .unwrap_or_else(|e| panic!("{e}"));
    // Created by the tunnel: with the domain's default buffer, not ours.
    let plant_domain =
        Domain::at(domains.root(Side::Plant), effective_uid(), RootSource::Env).unwrap();
    let defaults = &Config::default().defaults.publish_subscribe;
    let u = ServiceName::new(&run.service("u")).unwrap();
    let details = <ipc::Service as hinf_wire::iceoryx2::service::Service>::details(
        &u,
        plant_domain.config(),
        MessagingPattern::PublishSubscribe,
    )
    .unwrap()
    .expect("u exists in the plant's domain");
    let created = details.static_details.publish_subscribe();
    assert_eq!(
        created.subscriber_max_buffer_size(),
        defaults.subscriber_max_buffer_size
    );
    assert_ne!(
        created.subscriber_max_buffer_size(),
        hinf_wire::transport::SERVICE_MAX_BUFFER,
        "the test needs the domain default to differ from ours"
    );

    let mut plant_args = PlantArgs::new(design(), run.clone());
    plant_args.mode = Mode::Lockstep;
    plant_args.steps = Some(DIRECT_STEPS);
    plant_args.relayed = true;
    let mut plant = Proc::launch(
        Launch::new("plant-sim", bin("plant-sim"), plant_args.to_args())
            .with_env(hinf_loop::link::ROOT_ENV, root(Side::Plant)),
    );
    let summary = plant.plant_summary(GUARD);
    assert!(plant.wait_exit(GUARD).success(), "{}", plant.stderr());
    assert!(
        controller.wait_exit(GUARD).success(),
        "{}",
        controller.stderr()
    );
    assert_eq!(summary.samples, DIRECT_STEPS);
    assert_eq!(
        summary.answered, DIRECT_STEPS,
        "every sample answered across the link"
    );
    assert!(summary.contiguous);
    tunnels.stop();
    drop(domains);
    std::fs::remove_dir_all(&dir).ok();
}

/// Samples of the realtime test (10 s at ts = 0.05 s).
const REALTIME_STEPS: &str = "200";

#[test]
fn realtime_across_the_link_accounts_for_every_sample_and_reports_the_extra_delay() {
    if !link_ready() {
        return;
    }
    let _cores = integration_tests::both_cores();
    let run_id = unique_run_id("link-rt");
    let dir = scratch_dir(&run_id);
    let out = dir.join("out");
    hinf_run(
        &run_id,
        &out,
        &[
            "--mode",
            "realtime",
            "--link",
            "zenoh",
            "--steps",
            REALTIME_STEPS,
        ],
    );
    let report = read_run_json(&out);
    let plant = report.plant.as_ref().expect("the plant's summary");
    let steps: u64 = REALTIME_STEPS.parse().unwrap();
    assert_eq!(plant.samples, steps);
    // Nothing silent: each period is answered or counted as a safe actuation.
    assert_eq!(
        plant.answered + plant.safe_periods,
        plant.samples,
        "{plant:?}"
    );
    assert!(plant.deadline_misses <= plant.safe_periods, "{plant:?}");
    let link = report.link.expect("run.json has `link`");
    let extra = link
        .extra_delay
        .expect("apply-on-arrival is the default across the link");
    assert_eq!(
        extra.samples,
        plant.answered - 1,
        "every answer after u[0] applied on arrival"
    );
    let margin = link.delay_margin_s.expect("the design's delay margin");
    assert_eq!(link.margin_covers_max, Some(extra.max_us * 1e-6 < margin));
    std::fs::remove_dir_all(&dir).ok();
}
