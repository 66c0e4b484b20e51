//! docs/protocol.md says what the code does: its tables (constants, service
//! settings, sizes, offsets, bits, refusal codes, timeouts, exit statuses)
//! and the numbers of its examples are parsed and compared with the Rust
//! constants, `core::mem::offset_of!`, the settings of services our ports
//! really create, and the processes' `--help`.

use std::collections::BTreeMap;
use std::mem::{align_of, offset_of, size_of};
use std::process::Command;
use std::time::Duration;

use hinf_loop::args::*;
use hinf_loop::deadline::Deadline;
use hinf_loop::exit::Exit;
use hinf_loop::run_id::RunId;
use hinf_wire::iceoryx2::prelude::*;
use hinf_wire::transport::{self, ControllerPorts, PlantPorts};
use hinf_wire::{
    ACTUATION_TYPE_NAME, Actuation, HELLO_INTERVAL, HELLO_TYPE_NAME, Hello, MEASUREMENT_TYPE_NAME,
    Measurement, NO_IDENTITY, PERIOD_REL_TOL, PROTOCOL_VERSION, REFUSAL_OTHER, Refusal,
    controller_status, hello_flags, plant_identity, plant_status,
};
use integration_tests::{bin, unique_run_id, workspace_root};

fn doc() -> String {
    std::fs::read_to_string(workspace_root().join("docs/protocol.md")).expect("docs/protocol.md")
}

/// The cells of a table row, trimmed, every backtick removed.
fn cells(line: &str) -> Vec<String> {
    let inner = line.trim();
    let inner = inner.strip_prefix('|').unwrap_or(inner);
    let inner = inner.strip_suffix('|').unwrap_or(inner);
    inner
        .split('|')
        .map(|c| c.trim().replace('`', ""))
        .collect()
}

/// The body rows of the `n`-th table (from 0) after the line `heading`.
fn table(doc: &str, heading: &str, n: usize) -> Vec<Vec<String>> {
    let mut lines = doc.lines().skip_while(|l| *l != heading);
    assert!(lines.next().is_some(), "no heading {heading:?}");
    let mut tables: Vec<Vec<Vec<String>>> = Vec::new();
    let mut in_table = false;
    for l in lines {
        if l.starts_with("## ") || (l.starts_with("### ") && !tables.is_empty() && !in_table) {
            break;
        }
        if l.starts_with('|') {
            if !in_table {
                tables.push(Vec::new());
                in_table = true;
            }
            tables.last_mut().unwrap().push(cells(l));
        } else {
            in_table = false;
        }
    }
    let t = tables
        .get(n)
        .unwrap_or_else(|| panic!("table {n} under {heading:?}"));
    // Header and the |---| line.
    t[2..].to_vec()
}

/// A two-column-or-more table as first cell → second cell.
fn map(rows: &[Vec<String>]) -> BTreeMap<String, String> {
    rows.iter().map(|r| (r[0].clone(), r[1].clone())).collect()
}

/// The number a cell states ("at least 2" → 2).
fn number(cell: &str) -> usize {
    cell.split_whitespace()
        .find_map(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no number in {cell:?}"))
}

fn deadline(cell: &str) -> Deadline {
    cell.parse()
        .unwrap_or_else(|e| panic!("{cell:?} is not a deadline: {e}"))
}

#[test]
fn the_constants_table_is_the_code() {
    let rows = map(&table(&doc(), "## Constants", 0));
    let dur = |k: &str| deadline(&rows[k]).at(1.0);
    let expected: BTreeMap<&str, bool> = [
        (
            "PROTOCOL_VERSION",
            rows["PROTOCOL_VERSION"] == PROTOCOL_VERSION.to_string(),
        ),
        ("HELLO_INTERVAL", dur("HELLO_INTERVAL") == HELLO_INTERVAL),
        (
            "PERIOD_REL_TOL",
            rows["PERIOD_REL_TOL"].parse::<f64>() == Ok(PERIOD_REL_TOL),
        ),
        (
            "NO_IDENTITY",
            rows["NO_IDENTITY"] == NO_IDENTITY.to_string(),
        ),
        (
            "REFUSAL_OTHER",
            rows["REFUSAL_OTHER"] == REFUSAL_OTHER.to_string(),
        ),
        (
            "REALTIME_STARTUP_GRACE_S",
            dur("REALTIME_STARTUP_GRACE_S") == Duration::from_secs_f64(REALTIME_STARTUP_GRACE_S),
        ),
        ("SETUP_DEADLINE", dur("SETUP_DEADLINE") == SETUP_DEADLINE),
        (
            "SETUP_HANG_LIMIT",
            dur("SETUP_HANG_LIMIT") == SETUP_HANG_LIMIT,
        ),
    ]
    .into();
    assert_eq!(
        rows.keys().map(String::as_str).collect::<Vec<_>>(),
        expected.keys().copied().collect::<Vec<_>>(),
        "every constant of the page is checked"
    );
    for (name, ok) in expected {
        assert!(ok, "{name} = {} in docs/protocol.md", rows[name]);
    }
    let d = doc();
    assert!(d.contains(&format!("This is protocol version **{PROTOCOL_VERSION}**")));
    assert!(d.contains(&format!("- **{PROTOCOL_VERSION}**: ")));
    assert!(d.contains(&format!(
        "every `HELLO_INTERVAL` ({} ms)",
        HELLO_INTERVAL.as_millis()
    )));
    assert!(d.contains(&format!("iceoryx2 {}", transport::ICEORYX2_VERSION)));
}

#[test]
fn the_domain_example_is_the_code() {
    let d = doc();
    let root = "/tmp/hinf-iox2-0";
    let prefix = hinf_wire::domain::prefix_for(0, std::path::Path::new(root));
    assert!(
        d.contains(&format!(
            "uid 0 with the root `{root}` has the prefix `{prefix}`"
        )),
        "the prefix of {root} is {prefix}"
    );
    assert!(d.contains(&format!("`<root>/{}`", hinf_wire::domain::CONFIG_FILE)));
    assert!(d.contains(&format!("`${}`", hinf_wire::domain::ROOT_ENV)));
}

#[test]
fn the_services_and_their_settings_are_what_our_ports_create() {
    let d = doc();
    let r: RunId = "R".parse().unwrap();
    let services = table(&d, "## Services", 0);
    let names = [
        ("y", Some(MEASUREMENT_TYPE_NAME)),
        ("u", Some(ACTUATION_TYPE_NAME)),
        ("hello", Some(HELLO_TYPE_NAME)),
        ("y-ready", None),
        ("u-ready", None),
    ];
    assert_eq!(services.len(), names.len());
    for (row, (what, payload)) in services.iter().zip(names) {
        assert_eq!(row[0], r.service(what));
        assert_eq!(row[2], payload.unwrap_or(""), "{what}");
    }

    // The settings of services our processes create, read back from iceoryx2.
    let run: RunId = unique_run_id("protocol-doc").parse().unwrap();
    let plant = PlantPorts::open(&run).unwrap();
    let ctl = ControllerPorts::open(&run).unwrap();
    let node = NodeBuilder::new()
        .config(transport::config().unwrap())
        .create::<ipc::Service>()
        .unwrap();
    let y = node
        .service_builder(&ServiceName::new(&run.service("y")).unwrap())
        .publish_subscribe::<Measurement>()
        .open()
        .unwrap();
    let ready = node
        .service_builder(&ServiceName::new(&run.service("y-ready")).unwrap())
        .event()
        .open()
        .unwrap();
    let ps = y.static_config();
    let pubsub = map(&table(&d, "### Creation settings", 0));
    let want: BTreeMap<String, String> = [
        ("history_size", ps.history_size().to_string()),
        (
            "subscriber_max_buffer_size",
            ps.subscriber_max_buffer_size().to_string(),
        ),
        ("enable_safe_overflow", ps.has_safe_overflow().to_string()),
        ("max_publishers", ps.max_publishers().to_string()),
        ("max_subscribers", ps.max_subscribers().to_string()),
        ("max_nodes", ps.max_nodes().to_string()),
        (
            "subscriber_max_borrowed_samples",
            ps.subscriber_max_borrowed_samples().to_string(),
        ),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    assert_eq!(pubsub, want);
    let ev = ready.static_config();
    let none = |o: Option<String>| o.unwrap_or_else(|| "none".into());
    let events = map(&table(&d, "### Creation settings", 1));
    let lifecycle = [
        ev.notifier_created_event(),
        ev.notifier_dropped_event(),
        ev.notifier_dead_event(),
    ];
    assert!(lifecycle.iter().all(Option::is_none), "{lifecycle:?}");
    let want: BTreeMap<String, String> = [
        ("max_notifiers", ev.max_notifiers().to_string()),
        ("max_listeners", ev.max_listeners().to_string()),
        ("max_nodes", ev.max_nodes().to_string()),
        ("event_id_max_value", ev.event_id_max_value().to_string()),
        ("deadline", none(ev.deadline().map(|d| format!("{d:?}")))),
        (
            "notifier_created_event, notifier_dropped_event, notifier_dead_event",
            "none".to_string(),
        ),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    assert_eq!(events, want);
    let subs = map(&table(&d, "### Creation settings", 2));
    assert_eq!(
        number(&subs["controller on y"]),
        ctl.measurements.buffer_size()
    );
    assert_eq!(number(&subs["plant on u"]), plant.actuations.buffer_size());
    assert_eq!(number(&subs["plant on hello"]), plant.hellos.buffer_size());
    assert!(d.contains(&format!(
        "The controller's queue of {} lets it step every `y[k]` in order after a stall of\nup to {} periods",
        transport::MEASUREMENT_QUEUE,
        transport::MEASUREMENT_QUEUE
    )));
}

#[test]
fn the_conforming_peer_is_what_the_open_checks() {
    let d = doc();
    let req = map(&table(&d, "### A conforming peer", 0));
    assert_eq!(number(&req["history_size"]), transport::SERVICE_HISTORY);
    assert_eq!(
        req["enable_safe_overflow"],
        transport::SAFE_OVERFLOW.to_string()
    );
    assert_eq!(number(&req["max_nodes"]), transport::MIN_NODES_PER_SERVICE);
    assert_eq!(
        number(&req["events: max_nodes"]),
        transport::MIN_NODES_PER_SERVICE
    );
    assert!(req["payload type"].contains(&format!("at least {}", align_of::<Measurement>())));
    // The claims about iceoryx2's own defaults.
    let defaults = Config::default().defaults;
    let ps = &defaults.publish_subscribe;
    assert_eq!(ps.publisher_history_size, transport::SERVICE_HISTORY);
    assert_eq!(ps.enable_safe_overflow, transport::SAFE_OVERFLOW);
    assert!(d.contains(&format!(
        "{} nodes for pub/sub and {} for events",
        ps.max_nodes, defaults.event.max_nodes
    )));
    assert!(d.contains(&format!(
        "created with {} fails",
        ps.subscriber_max_buffer_size
    )));
    assert!(d.contains(&format!(
        "iceoryx2's default is {}; a relay",
        ps.max_publishers
    )));
    assert!(ps.max_publishers > transport::MAX_PUBLISHERS_PER_SERVICE);
}

#[test]
fn the_types_table_and_the_field_offsets_are_the_layout() {
    let d = doc();
    let types = table(&d, "## Types", 0);
    let want = [
        (
            "Measurement",
            MEASUREMENT_TYPE_NAME,
            size_of::<Measurement>(),
            align_of::<Measurement>(),
        ),
        (
            "Actuation",
            ACTUATION_TYPE_NAME,
            size_of::<Actuation>(),
            align_of::<Actuation>(),
        ),
        (
            "Hello",
            HELLO_TYPE_NAME,
            size_of::<Hello>(),
            align_of::<Hello>(),
        ),
    ];
    assert_eq!(types.len(), want.len());
    for (row, (ty, name, size, align)) in types.iter().zip(want) {
        assert_eq!(
            (
                row[0].as_str(),
                row[1].as_str(),
                number(&row[2]),
                number(&row[3])
            ),
            (ty, name, size, align)
        );
    }
    /// (field, offset, size) in declaration order.
    type Fields = Vec<(&'static str, usize, usize)>;
    macro_rules! fields {
        ($t:ty: $($f:ident: $ft:ty),* $(,)?) => {
            vec![$((stringify!($f), offset_of!($t, $f), size_of::<$ft>())),*]
        };
    }
    let layouts: [(&str, usize, Fields); 3] = [
        (
            "### Measurement",
            size_of::<Measurement>(),
            fields!(Measurement: version: u32, status: u32, reason: u32, pid: u32, seq: u64,
                session: u64, plant: u64, t: f64, ts: f64, y: f64, r: f64, u_applied: f64),
        ),
        (
            "### Actuation",
            size_of::<Actuation>(),
            fields!(Actuation: version: u32, status: u32, reason: u32, reserved: u32, seq: u64,
                session: u64, plant: u64, u: f64),
        ),
        (
            "### Hello",
            size_of::<Hello>(),
            fields!(Hello: version: u32, flags: u32, session: u64, pid: u32, reserved: u32,
                ts: f64, plant_identity: u64),
        ),
    ];
    for (heading, size, fields) in layouts {
        // Every byte is a field: the list is the whole struct.
        assert_eq!(fields.iter().map(|f| f.2).sum::<usize>(), size, "{heading}");
        let rows = table(&d, heading, 0);
        assert_eq!(rows.len(), fields.len(), "{heading}");
        for (row, (name, offset, fsize)) in rows.iter().zip(fields) {
            let ty_size = match row[2].as_str() {
                "u32" => 4,
                "u64" | "f64" => 8,
                other => panic!("{heading} {name}: type {other}"),
            };
            assert_eq!(
                (number(&row[0]), row[1].as_str(), ty_size),
                (offset, name, fsize),
                "{heading}"
            );
        }
    }
}

/// Check a bits table against (name, value) pairs.
fn bits(heading: &str, want: &[(&str, u32)]) {
    let rows = table(&doc(), heading, 0);
    assert_eq!(rows.len(), want.len(), "{heading}");
    for (row, (name, value)) in rows.iter().zip(want) {
        let bit: u32 = row[0].parse().unwrap();
        assert_eq!(
            (row[2].as_str(), 1u32 << bit, number(&row[1]) as u32),
            (*name, *value, *value),
            "{heading}"
        );
    }
}

#[test]
fn the_bits_and_refusal_codes_are_the_code() {
    use controller_status as c;
    use plant_status as p;
    bits(
        "### Plant status",
        &[
            ("LOCKSTEP", p::LOCKSTEP),
            ("EVENT_WAKE", p::EVENT_WAKE),
            ("RESUME", p::RESUME),
            ("SAFE_ACTUATION", p::SAFE_ACTUATION),
            ("CONTROLLER_LOST", p::CONTROLLER_LOST),
            ("REJECTED", p::REJECTED),
            ("FINAL", p::FINAL),
            ("LATE_ACTUATION", p::LATE_ACTUATION),
        ],
    );
    bits(
        "### Controller status",
        &[
            ("SATURATED", c::SATURATED),
            ("EVENT_WAKE", c::EVENT_WAKE),
            ("GAP", c::GAP),
            ("JOINED", c::JOINED),
            ("REFUSED", c::REFUSED),
        ],
    );
    bits(
        "### Hello flags",
        &[("EVENT_WAKE", hello_flags::EVENT_WAKE)],
    );
    let rows = table(&doc(), "### Refusal codes", 0);
    let want = [
        Refusal::Version,
        Refusal::Period,
        Refusal::Identity,
        Refusal::RunTaken,
        Refusal::Other(REFUSAL_OTHER),
    ];
    assert_eq!(rows.len(), want.len());
    for (row, r) in rows.iter().zip(want) {
        let code: u32 = row[0].parse().unwrap();
        assert_eq!((code, row[1].as_str()), (r.code(), r.name()));
        assert_eq!(Refusal::from_code(code), r);
    }
}

#[test]
fn the_worked_identity_is_the_code() {
    let d = doc();
    let design =
        hinf::design::Design::load(&workspace_root().join("designs/smith-k0.5.toml")).unwrap();
    let plant = &design.problem.plant;
    let (num, den, ts) = ([2.0], [1.0, 3.0, 2.0], 0.05);
    let id = plant_identity(&num, &den, ts).unwrap();
    assert_eq!(plant.identity(design.deploy.discrete.ts).unwrap(), id);
    assert!(
        d.contains(&format!("to the identity `{id:#018x}`")),
        "the identity is {id:#018x}"
    );
    // The byte dump hashes (FNV-1a 64, written out here) to the same value.
    let at = d.find("Worked example").unwrap();
    let block = &d[at..];
    let start = block.find("```text\n").unwrap() + "```text\n".len();
    let dump = &block[start..start + block[start..].find("```").unwrap()];
    let bytes: Vec<u8> = dump
        .split_whitespace()
        .map(|h| u8::from_str_radix(h, 16).unwrap())
        .collect();
    assert!(d.contains(&format!("hashes these {} bytes", bytes.len())));
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    });
    assert_eq!(h, id, "the byte dump of docs/protocol.md");
}

#[test]
fn the_timeouts_table_is_the_defaults() {
    let rows = table(&doc(), "## Timeouts", 0);
    let want = [
        (
            "--controller-timeout",
            DEFAULT_CONTROLLER_TIMEOUT_REALTIME,
            DEFAULT_LOCKSTEP_TIMEOUT,
        ),
        (
            "--plant-timeout",
            DEFAULT_PLANT_TIMEOUT_REALTIME,
            DEFAULT_LOCKSTEP_TIMEOUT,
        ),
        ("--stall-limit", DEFAULT_STALL_LIMIT, DEFAULT_STALL_LIMIT),
        (
            "--hello-timeout",
            DEFAULT_HELLO_TIMEOUT,
            DEFAULT_HELLO_TIMEOUT,
        ),
    ];
    assert_eq!(rows.len(), want.len());
    for (row, (flag, realtime, lockstep)) in rows.iter().zip(want) {
        assert_eq!(
            (row[0].as_str(), deadline(&row[2]), deadline(&row[3])),
            (flag, realtime, lockstep)
        );
    }
}

#[test]
fn the_exit_statuses_are_exit_all_and_both_helps_list_them() {
    let rows = table(&doc(), "## Exit statuses", 0);
    assert_eq!(rows.len(), Exit::ALL.len());
    for (row, e) in rows.iter().zip(Exit::ALL) {
        assert_eq!(
            (number(&row[0]), row[1].as_str(), row[2].as_str()),
            (usize::from(e.code()), e.meaning(), e.detail())
        );
    }
    for process in ["plant-sim", "controller-node"] {
        let out = Command::new(bin(process)).arg("--help").output().unwrap();
        let help = String::from_utf8(out.stdout).unwrap();
        assert!(help.contains(&Exit::help()), "{process} --help:\n{help}");
    }
}

#[test]
fn the_relayed_settings_leave_room_for_one_relay_port() {
    let d = doc();
    let rows = table(&d, "### Relayed services (`--relayed`)", 0);
    let relayed = |what: &str| -> (usize, usize) {
        let row = rows
            .iter()
            .find(|r| r[0] == what)
            .unwrap_or_else(|| panic!("no row {what}"));
        (number(&row[1]), number(&row[2]))
    };
    assert_eq!(
        relayed("max_publishers"),
        (
            transport::MAX_PUBLISHERS_PER_SERVICE + transport::RELAY_PORTS,
            transport::MAX_PUBLISHERS_PER_SERVICE
        )
    );
    assert_eq!(
        relayed("max_subscribers"),
        (
            transport::MAX_SUBSCRIBERS_PER_SERVICE + transport::RELAY_PORTS,
            transport::MAX_SUBSCRIBERS_PER_SERVICE
        )
    );
    assert!(d.contains(&format!("`RELAY_PORTS` = {}", transport::RELAY_PORTS)));
    // The claim about the mirrors a tunnel creates: iceoryx2's defaults.
    let ps = Config::default().defaults.publish_subscribe;
    assert!(d.contains(&format!(
        "(iceoryx2's: {} publishers,\n  {} subscribers, a subscriber buffer of {}, history {}, safe overflow)",
        ps.max_publishers,
        ps.max_subscribers,
        ps.subscriber_max_buffer_size,
        ps.publisher_history_size
    )));
    assert!(ps.enable_safe_overflow);
}
