//! `DelayLine` against a `VecDeque` model.

use std::collections::VecDeque;

use controller_core::delay::DelayLine;
use proptest::prelude::*;

use crate::common;
use common::proptest_cases;

#[derive(Clone, Debug)]
enum Op {
    Push(i32),
    At(usize),
    Delay(i32, usize),
    Fill(i32),
}

fn ops() -> impl Strategy<Value = Vec<Op>> {
    proptest::collection::vec(
        prop_oneof![
            4 => any::<i32>().prop_map(Op::Push),
            4 => (0usize..80).prop_map(Op::At),
            4 => (any::<i32>(), 0usize..80).prop_map(|(x, d)| Op::Delay(x, d)),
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
            Op::Delay(x, d) => {
                // x delayed by d: x itself for d = 0, else the sample pushed d pushes ago.
                let expected = if d == 0 {
                    Some(x)
                } else {
                    model.get(d - 1).copied()
                };
                // delay_or is the same step with a default for a delay beyond the line.
                let mut copy = line;
                prop_assert_eq!(
                    copy.delay_or(x, d, -1),
                    expected.unwrap_or(-1),
                    "delay_or {}",
                    d
                );
                // delay_lag(x, d − 1) is the same step for 1 ≤ d ≤ N (a larger lag wraps).
                if (1..=N).contains(&d) {
                    let mut lagged = line;
                    prop_assert_eq!(
                        Some(lagged.delay_lag(x, d - 1)),
                        expected,
                        "delay_lag {}",
                        d - 1
                    );
                    let mut reference = line;
                    reference.delay(x, d);
                    prop_assert_eq!(lagged, reference, "delay_lag leaves the line as delay does");
                }
                prop_assert_eq!(line.delay(x, d), expected, "delay {}", d);
                prop_assert_eq!(copy, line, "delay_or leaves the line as delay does");
                model.push_front(x);
                model.truncate(N);
            }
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
        // Power-of-two capacities take the masked ring.
        check::<64>(&ops)?;
    }
}
