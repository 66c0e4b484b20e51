//! `include/hinf_wire.h` against the Rust definitions: the header is compiled
//! with the system C compiler, and a program built from it prints every size,
//! alignment, field offset, constant and a few plant identities, which must
//! equal what this crate says.

use std::collections::BTreeMap;
use std::mem::{align_of, offset_of, size_of};
use std::path::Path;
use std::process::Command;

use hinf_wire::{
    Actuation, Hello, Measurement, NO_IDENTITY, PROTOCOL_VERSION, REFUSAL_OTHER, Refusal,
    controller_status, hello_flags, plant_identity, plant_status,
};

/// Plants whose identity the C recipe must reproduce: (num, den, ts).
const PLANTS: &[(&[f64], &[f64], f64)] = &[
    (&[2.0], &[1.0, 3.0, 2.0], 0.05),
    (&[0.0, 1.5], &[10.0, 1.0], 0.1),
    (&[0.2], &[1.0, 0.0], 0.02),
    (&[-2.0, -0.0], &[0.0, 2.0, 6.0, 4.0], 0.001),
    (&[1.0], &[1.0, 0.2, 1.0], 0.05),
];

fn c_array(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("{{{}}}", items.join(", "))
}

/// The C program: one `name value` line per fact.
fn program() -> String {
    let mut body = String::new();
    let fields: &[(&str, &[&str])] = &[
        (
            "hinf_measurement",
            &[
                "version",
                "status",
                "reason",
                "pid",
                "seq",
                "session",
                "plant",
                "t",
                "ts",
                "y",
                "r",
                "u_applied",
            ],
        ),
        (
            "hinf_actuation",
            &[
                "version", "status", "reason", "reserved", "seq", "session", "plant", "u",
            ],
        ),
        (
            "hinf_hello",
            &[
                "version",
                "flags",
                "session",
                "pid",
                "reserved",
                "ts",
                "plant_identity",
            ],
        ),
    ];
    for (ty, names) in fields {
        body += &format!("  printf(\"size.{ty} %zu\\n\", sizeof({ty}));\n");
        body += &format!("  printf(\"align.{ty} %zu\\n\", _Alignof({ty}));\n");
        for f in *names {
            body += &format!("  printf(\"offset.{ty}.{f} %zu\\n\", offsetof({ty}, {f}));\n");
        }
    }
    for c in [
        "HINF_PROTOCOL_VERSION",
        "HINF_PLANT_LOCKSTEP",
        "HINF_PLANT_EVENT_WAKE",
        "HINF_PLANT_RESUME",
        "HINF_PLANT_SAFE_ACTUATION",
        "HINF_PLANT_CONTROLLER_LOST",
        "HINF_PLANT_REJECTED",
        "HINF_PLANT_FINAL",
        "HINF_PLANT_LATE_ACTUATION",
        "HINF_CONTROLLER_SATURATED",
        "HINF_CONTROLLER_EVENT_WAKE",
        "HINF_CONTROLLER_GAP",
        "HINF_CONTROLLER_JOINED",
        "HINF_CONTROLLER_REFUSED",
        "HINF_HELLO_EVENT_WAKE",
        "HINF_REFUSAL_VERSION",
        "HINF_REFUSAL_PERIOD",
        "HINF_REFUSAL_IDENTITY",
        "HINF_REFUSAL_RUN_TAKEN",
        "HINF_REFUSAL_OTHER",
        "HINF_NO_IDENTITY",
    ] {
        body += &format!("  printf(\"const.{c} %u\\n\", (unsigned){c});\n");
    }
    for name in [
        "HINF_MEASUREMENT_TYPE_NAME",
        "HINF_ACTUATION_TYPE_NAME",
        "HINF_HELLO_TYPE_NAME",
    ] {
        body += &format!("  printf(\"name.{name} %s\\n\", {name});\n");
    }
    for (i, (num, den, ts)) in PLANTS.iter().enumerate() {
        body += &format!(
            "  {{ const double n[] = {}; const double d[] = {};\n    printf(\"identity.{i} %llu\\n\", (unsigned long long)hinf_plant_identity(n, {}, d, {}, {ts:?})); }}\n",
            c_array(num),
            c_array(den),
            num.len(),
            den.len()
        );
    }
    format!(
        "#include <stdio.h>\n#include \"hinf_wire.h\"\nint main(void) {{\n{body}  return 0;\n}}\n"
    )
}

/// What the Rust side says, in the program's vocabulary.
fn expected() -> BTreeMap<String, String> {
    let mut e = BTreeMap::new();
    let mut put = |k: String, v: String| {
        e.insert(k, v);
    };
    macro_rules! layout {
        ($ty:ty, $c:literal, [$($f:ident),+]) => {
            put(format!("size.{}", $c), size_of::<$ty>().to_string());
            put(format!("align.{}", $c), align_of::<$ty>().to_string());
            $(put(format!("offset.{}.{}", $c, stringify!($f)), offset_of!($ty, $f).to_string());)+
        };
    }
    layout!(
        Measurement,
        "hinf_measurement",
        [
            version, status, reason, pid, seq, session, plant, t, ts, y, r, u_applied
        ]
    );
    layout!(
        Actuation,
        "hinf_actuation",
        [version, status, reason, reserved, seq, session, plant, u]
    );
    layout!(
        Hello,
        "hinf_hello",
        [version, flags, session, pid, reserved, ts, plant_identity]
    );
    let consts: &[(&str, u32)] = &[
        ("HINF_PROTOCOL_VERSION", PROTOCOL_VERSION),
        ("HINF_PLANT_LOCKSTEP", plant_status::LOCKSTEP),
        ("HINF_PLANT_EVENT_WAKE", plant_status::EVENT_WAKE),
        ("HINF_PLANT_RESUME", plant_status::RESUME),
        ("HINF_PLANT_SAFE_ACTUATION", plant_status::SAFE_ACTUATION),
        ("HINF_PLANT_CONTROLLER_LOST", plant_status::CONTROLLER_LOST),
        ("HINF_PLANT_REJECTED", plant_status::REJECTED),
        ("HINF_PLANT_FINAL", plant_status::FINAL),
        ("HINF_PLANT_LATE_ACTUATION", plant_status::LATE_ACTUATION),
        ("HINF_CONTROLLER_SATURATED", controller_status::SATURATED),
        ("HINF_CONTROLLER_EVENT_WAKE", controller_status::EVENT_WAKE),
        ("HINF_CONTROLLER_GAP", controller_status::GAP),
        ("HINF_CONTROLLER_JOINED", controller_status::JOINED),
        ("HINF_CONTROLLER_REFUSED", controller_status::REFUSED),
        ("HINF_HELLO_EVENT_WAKE", hello_flags::EVENT_WAKE),
        ("HINF_REFUSAL_VERSION", Refusal::Version.code()),
        ("HINF_REFUSAL_PERIOD", Refusal::Period.code()),
        ("HINF_REFUSAL_IDENTITY", Refusal::Identity.code()),
        ("HINF_REFUSAL_RUN_TAKEN", Refusal::RunTaken.code()),
        ("HINF_REFUSAL_OTHER", REFUSAL_OTHER),
        ("HINF_NO_IDENTITY", NO_IDENTITY as u32),
    ];
    for (c, v) in consts {
        put(format!("const.{c}"), v.to_string());
    }
    put(
        "name.HINF_MEASUREMENT_TYPE_NAME".into(),
        hinf_wire::MEASUREMENT_TYPE_NAME.into(),
    );
    put(
        "name.HINF_ACTUATION_TYPE_NAME".into(),
        hinf_wire::ACTUATION_TYPE_NAME.into(),
    );
    put(
        "name.HINF_HELLO_TYPE_NAME".into(),
        hinf_wire::HELLO_TYPE_NAME.into(),
    );
    for (i, (num, den, ts)) in PLANTS.iter().enumerate() {
        let id = plant_identity(num, den, *ts).expect("a well-formed plant");
        put(format!("identity.{i}"), id.to_string());
    }
    e
}

#[test]
fn the_c_header_has_the_rust_layout_constants_and_identity() {
    let dir = std::env::temp_dir().join(format!("hinf-wire-c-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join("check.c");
    let exe = dir.join("check");
    std::fs::write(&src, program()).unwrap();
    let include = Path::new(env!("CARGO_MANIFEST_DIR")).join("include");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1", "-I"])
        .arg(&include)
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| {
            panic!("this test needs a C compiler ({cc}: {e}); install gcc or set CC")
        });
    assert!(
        out.status.success(),
        "the header does not compile:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&exe).output().unwrap();
    assert!(run.status.success());
    let got: BTreeMap<String, String> = String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_once(' '))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let want = expected();
    assert_eq!(got.len(), want.len(), "facts printed: {got:?}");
    let diff: Vec<String> = want
        .iter()
        .filter(|(k, v)| got.get(*k) != Some(v))
        .map(|(k, v)| format!("{k}: Rust {v}, C {:?}", got.get(k)))
        .collect();
    assert!(diff.is_empty(), "the header disagrees with Rust: {diff:#?}");
    std::fs::remove_dir_all(&dir).ok();
}
