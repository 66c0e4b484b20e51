//! `DelayLine` against a `VecDeque` model.

use std::collections::VecDeque;

use controller_core::delay::DelayLine;
use proptest::prelude::*;

mod common;
use common::proptest_cases;

#[derive(Clone, Debug)]
enum Op {
    Push(i32),
    At(usize),
    Fill(i32),
}

fn ops() -> impl Strategy<Value = Vec<Op>> {
    proptest::collection::vec(
        prop_oneof![
            4 => any::<i32>().prop_map(Op::Push),
            4 => (0usize..80).prop_map(Op::At),
            1 => any::<i32>().prop_map(Op::Fill),
        ],
        0..400,
    )
}

/// Runs `ops` on a line of capacity N and on the model: newest at the front, N entries.
fn check<const N: usize>(ops: &[Op]) -> Result<(), TestCaseError> {
    let mut line = DelayLine::<i32, N>::new(7);
    let mut model: VecDeque<i32> = std::iter::repeat_n(7, N).collect();
    for op in ops {
        match *op {
            Op::Push(x) => {
                line.push(x);
                model.push_front(x);
                model.truncate(N);
            }
            Op::At(lag) => prop_assert_eq!(line.at(lag), model.get(lag).copied(), "lag {}", lag),
            Op::Fill(x) => {
                line.fill(x);
                model.iter_mut().for_each(|m| *m = x);
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: proptest_cases(256), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn matches_vecdeque_model(ops in ops()) {
        check::<0>(&ops)?;
        check::<1>(&ops)?;
        check::<2>(&ops)?;
        check::<7>(&ops)?;
        check::<60>(&ops)?;
    }
}
