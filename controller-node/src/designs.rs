//! The coefficient sets generated at build time from `designs/*.toml`.
//!
//! `build.rs` runs `hinf::codegen::generate_dir` on `../designs` into
//! OUT_DIR; this module includes the result: one module per design (named
//! after it, `fig5-k50` → [`fig5_k50`]) with the [`CoefficientSet`] as a const
//! (`SET`), its f64/f32/Q31 section tables, the runtime's size parameters
//! (`NC`, `NM`, `ND`, `DELAY_LINE`) and the postcard `BLOB`.

use controller_core::CoefficientSet;

mod generated {
    include!(concat!(env!("OUT_DIR"), "/designs/all.rs"));
}

pub use generated::*;

/// The coefficient set of design `name` (as written in its file), if generated.
pub fn find(name: &str) -> Option<CoefficientSet> {
    NAMES
        .iter()
        .position(|n| *n == name)
        .map(|i| SETS[i].clone())
}

/// The postcard blob of design `name`, if generated.
pub fn blob(name: &str) -> Option<&'static [u8]> {
    NAMES.iter().position(|n| *n == name).map(|i| BLOBS[i])
}

/// The names of every generated design, sorted.
pub fn names() -> &'static [&'static str] {
    &NAMES
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_generated_const_equals_its_decoded_blob() {
        assert!(!names().is_empty());
        for &name in names() {
            let set = find(name).expect("listed names are found");
            let decoded = CoefficientSet::from_blob(blob(name).expect("a blob per name"))
                .unwrap_or_else(|e| panic!("{name}: blob rejected: {e}"));
            assert_eq!(set, decoded, "{name}");
            set.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }

    #[test]
    fn the_section_tables_match_the_set() {
        let s = fig5_k50::SET;
        assert_eq!(
            fig5_k50::CONTROLLER_F64.as_slice(),
            s.controller.sections.as_slice()
        );
        let q = s.q31.expect("q31 tables");
        assert_eq!(fig5_k50::CONTROLLER_Q31.as_slice(), q.controller.as_slice());
        for (f32s, f64s) in fig5_k50::CONTROLLER_F32
            .iter()
            .zip(fig5_k50::CONTROLLER_F64.iter())
        {
            for (a, b) in f32s.iter().zip(f64s.to_array()) {
                assert_eq!(*a, b as f32);
            }
        }
        let m = smith_k0_5::SET.smith.expect("a Smith model");
        assert_eq!(m.delay_line_len(), Some(smith_k0_5::DELAY_LINE as u32));
    }

    #[test]
    fn unknown_names_are_none() {
        assert!(find("no-such-design").is_none());
    }
}
