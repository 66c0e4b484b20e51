//! Services a foreign peer created before our processes started
//! (docs/protocol.md, "Services"): with iceoryx2's defaults they are opened
//! and a lockstep run gives the same samples as on services we create; with
//! a setting the loop cannot work with, each process ends with the named
//! error — the service, the setting, what it is and what it must be — and
//! exit status 4.
//!
//! The test's node is the "foreign peer": it uses this user's domain config
//! (`transport::config`), as docs/protocol.md tells a foreign client to.

use std::process::Command;
use std::time::Duration;

use hinf_loop::exit::Exit;
use hinf_loop::run_id::RunId;
use hinf_wire::iceoryx2::prelude::*;
use hinf_wire::transport;
use hinf_wire::{Actuation, Hello, Measurement};
use integration_tests::{Proc, bin, read_run_json, scratch_dir, unique_run_id};

use crate::loop_faults::{controller, design_file, plant};

/// Bounds a hang (a failure guard, not a synchronisation).
const HANG_GUARD: Duration = Duration::from_secs(60);

/// Samples of the lockstep runs (short: the point is the services, not the response).
const STEPS: u64 = 200;

type ForeignNode = hinf_wire::iceoryx2::node::Node<ipc::Service>;

/// A node of this user's domain, as a foreign client makes it.
fn foreign_node(run: &RunId) -> ForeignNode {
    transport::quiet_iceoryx2_log();
    NodeBuilder::new()
        .name(&NodeName::new(&format!("foreign-{run}")).unwrap())
        .config(transport::config().unwrap())
        .create::<ipc::Service>()
        .unwrap()
}

fn service(run: &RunId, what: &str) -> ServiceName {
    ServiceName::new(&run.service(what)).unwrap()
}

/// The run's five services created with iceoryx2's defaults (nothing set
/// but the payload type), kept alive by the returned values.
fn services_with_iceoryx2_defaults(node: &ForeignNode, run: &RunId) -> Vec<Box<dyn std::any::Any>> {
    let mut keep: Vec<Box<dyn std::any::Any>> = Vec::new();
    macro_rules! pubsub {
        ($t:ty, $what:literal) => {
            keep.push(Box::new(
                node.service_builder(&service(run, $what))
                    .publish_subscribe::<$t>()
                    .create()
                    .unwrap(),
            ))
        };
    }
    pubsub!(Measurement, "y");
    pubsub!(Actuation, "u");
    pubsub!(Hello, "hello");
    for what in ["y-ready", "u-ready"] {
        keep.push(Box::new(
            node.service_builder(&service(run, what))
                .event()
                .create()
                .unwrap(),
        ));
    }
    keep
}

/// `hinf run` in lockstep on run id `run`; returns run.csv's text.
fn hinf_run(run: &str) -> String {
    let out = scratch_dir(run).join("out");
    let status = Command::new(bin("hinf"))
        .args(["run", &design_file(), "--mode", "lockstep"])
        .args(["--steps", &STEPS.to_string()])
        .args(["--out", &out.display().to_string(), "--run-id", run])
        .status()
        .expect("run hinf");
    assert!(status.success(), "hinf run on {run} failed: {status}");
    let report = read_run_json(&out);
    assert!(report.contiguous, "{report:?}");
    let csv = std::fs::read_to_string(out.join("run.csv")).unwrap();
    std::fs::remove_dir_all(scratch_dir(run)).ok();
    csv
}

#[test]
fn services_a_foreign_peer_created_with_iceoryx2_defaults_are_opened_and_the_run_is_unchanged() {
    // iceoryx2's defaults differ from ours where it matters to the open:
    // a subscriber buffer of 2 (the controller's queue is 8), 2 publishers.
    let defaults = &transport::config().unwrap().defaults.publish_subscribe;
    assert!(defaults.subscriber_max_buffer_size < transport::MEASUREMENT_QUEUE);
    assert!(defaults.max_publishers > transport::MAX_PUBLISHERS_PER_SERVICE);

    let foreign_run = unique_run_id("foreign-defaults");
    let run: RunId = foreign_run.parse().unwrap();
    let node = foreign_node(&run);
    let _services = services_with_iceoryx2_defaults(&node, &run);
    let on_foreign = hinf_run(&foreign_run);
    // The same run on services our processes create (whose samples
    // loop_lockstep holds to the in-process loop bit for bit).
    let on_ours = hinf_run(&unique_run_id("own-services"));
    let rows = on_foreign.lines().count();
    assert_eq!(rows as u64, STEPS + 1, "a header and one row a sample");
    assert_eq!(
        on_foreign, on_ours,
        "the samples differ on foreign services"
    );
}

/// Start `proc` alone on services a foreign peer created wrong and check
/// that it ends at once with exit status 4 and the message naming
/// `service`, `setting = found` and `required`.
fn refused_with(mut p: Proc, service: &str, setting_found: &str, required: &str) {
    let status = p.wait_exit(HANG_GUARD);
    let err = p.stderr();
    assert_eq!(
        status.code(),
        Some(i32::from(Exit::Incompatible.code())),
        "stderr: {err}"
    );
    assert!(
        err.contains(&format!(
            "service {service} was created with {setting_found}; the loop needs {required}"
        )),
        "stderr: {err}"
    );
}

#[test]
fn a_measurement_service_with_a_history_is_refused_naming_the_setting() {
    let run_text = unique_run_id("foreign-history");
    let run: RunId = run_text.parse().unwrap();
    let node = foreign_node(&run);
    /// A history a foreign creator might give: samples a late subscriber gets.
    const FOREIGN_HISTORY: usize = 3;
    let _y = node
        .service_builder(&service(&run, "y"))
        .publish_subscribe::<Measurement>()
        .history_size(FOREIGN_HISTORY)
        .subscriber_max_buffer_size(transport::MEASUREMENT_QUEUE)
        .create()
        .unwrap();
    let y = run.service("y");
    let required = format!("{} (a late subscriber", transport::SERVICE_HISTORY);
    let found = format!("history_size = {FOREIGN_HISTORY}");
    refused_with(plant(&run_text, &["--steps", "10"]), &y, &found, &required);
    refused_with(controller(&run_text, &[]), &y, &found, &required);
}

#[test]
fn an_actuation_service_without_safe_overflow_is_refused_naming_the_setting() {
    let run_text = unique_run_id("foreign-overflow");
    let run: RunId = run_text.parse().unwrap();
    let node = foreign_node(&run);
    let _u = node
        .service_builder(&service(&run, "u"))
        .publish_subscribe::<Actuation>()
        .enable_safe_overflow(false)
        .create()
        .unwrap();
    let u = run.service("u");
    let required = format!("{} (a publisher must never block", transport::SAFE_OVERFLOW);
    refused_with(
        controller(&run_text, &[]),
        &u,
        "enable_safe_overflow = false",
        &required,
    );
    refused_with(
        plant(&run_text, &["--steps", "10"]),
        &u,
        "enable_safe_overflow = false",
        &required,
    );
}

#[test]
fn an_event_service_for_one_node_is_refused_naming_the_setting() {
    let run_text = unique_run_id("foreign-nodes");
    let run: RunId = run_text.parse().unwrap();
    let node = foreign_node(&run);
    let _ready = node
        .service_builder(&service(&run, "y-ready"))
        .event()
        .max_nodes(1)
        .create()
        .unwrap();
    let required = format!("at least {}", transport::MIN_NODES_PER_SERVICE);
    // The creator's node holds the one slot: iceoryx2 refuses the open itself.
    refused_with(
        plant(&run_text, &["--steps", "10"]),
        &run.service("y-ready"),
        "max_nodes = 1 (all in use)",
        &required,
    );
}

/// A payload called `hinf::wire::Hello` without the hello's layout.
#[repr(C)]
#[derive(Clone, Copy, Debug, ZeroCopySend)]
#[type_name("hinf::wire::Hello")]
struct ShortHello {
    version: u32,
    flags: u32,
    session: u64,
}

#[test]
fn a_hello_service_with_another_layout_is_refused_naming_both_layouts() {
    let run_text = unique_run_id("foreign-layout");
    let run: RunId = run_text.parse().unwrap();
    let node = foreign_node(&run);
    let _hello = node
        .service_builder(&service(&run, "hello"))
        .publish_subscribe::<ShortHello>()
        .create()
        .unwrap();
    let mut p = plant(&run_text, &["--steps", "10"]);
    let status = p.wait_exit(HANG_GUARD);
    let err = p.stderr();
    assert_eq!(
        status.code(),
        Some(i32::from(Exit::Incompatible.code())),
        "stderr: {err}"
    );
    let want = format!(
        "incompatible wire type on service {}: it carries hinf::wire::Hello ({} bytes, alignment {}), this process needs hinf::wire::Hello ({} bytes, alignment {})",
        run.service("hello"),
        std::mem::size_of::<ShortHello>(),
        std::mem::align_of::<ShortHello>(),
        std::mem::size_of::<Hello>(),
        std::mem::align_of::<Hello>(),
    );
    assert!(err.contains(&want), "stderr: {err}\nwanted: {want}");
}
