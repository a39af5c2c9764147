//! The informed scores `Q_biased ∓ w · I` of `informed_scores` and `add_heuristic` against
//! the formula computed here term by term, for both signs; mismatched lengths and
//! non-finite heuristic costs are typed errors naming the offending value.

use ibsr_core::Error;
use ibsr_core::select::{HeuristicSign, add_heuristic, informed_scores};

const Q: [f64; 4] = [1.5, -2.0, 0.25, 8.0];
const H: [f64; 4] = [3.0, 0.5, -1.0, 2.0];

/// `q + s · w · h` with `s = −1` for `Subtract` and `+1` for `PaperLiteral`.
fn formula(weight: f64, sign: HeuristicSign) -> Vec<f64> {
    let s = match sign {
        HeuristicSign::Subtract => -1.0,
        HeuristicSign::PaperLiteral => 1.0,
    };
    Q.iter().zip(&H).map(|(q, h)| q + s * weight * h).collect()
}

#[test]
fn scores_follow_the_formula_for_both_signs() {
    for sign in [HeuristicSign::Subtract, HeuristicSign::PaperLiteral] {
        for weight in [0.0, 0.5, 1.0, 3.0] {
            let expected = formula(weight, sign);
            let mut out = [f64::NAN; 4];
            informed_scores(&Q, &H, weight, sign, &mut out).unwrap();
            assert_eq!(out.to_vec(), expected, "{sign:?}, w = {weight}");
            let mut z = Q;
            add_heuristic(&mut z, &H, weight, sign).unwrap();
            assert_eq!(z.to_vec(), expected, "{sign:?}, w = {weight}");
        }
    }
    // Worked by hand: weight 0.5, the default sign: nearer the goal scores higher.
    let mut out = [0.0; 4];
    informed_scores(&Q, &H, 0.5, HeuristicSign::Subtract, &mut out).unwrap();
    assert_eq!(out, [0.0, -2.25, 0.75, 7.0]);
}

#[test]
fn mismatched_lengths_are_shape_errors() {
    let mut out3 = [0.0; 3];
    let mut out4 = [0.0; 4];
    let sign = HeuristicSign::Subtract;
    for result in [
        informed_scores(&Q, &H[..3], 1.0, sign, &mut out4),
        informed_scores(&Q, &H, 1.0, sign, &mut out3),
        informed_scores(&Q[..3], &H, 1.0, sign, &mut out3),
        add_heuristic(&mut out3, &H, 1.0, sign),
    ] {
        match result {
            Err(Error::ShapeMismatch { name, .. }) => assert_eq!(name, "heuristic"),
            other => panic!("{other:?}"),
        }
    }
    // Nothing was written.
    assert_eq!((out3, out4), ([0.0; 3], [0.0; 4]));
}

/// Every position, one or two bad values: the error names the first non-finite cost and
/// `add_heuristic` leaves the scores unchanged.
#[test]
fn non_finite_heuristic_costs_are_named() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for at in 0..4 {
            for also in [None, Some((at + 2) % 4)] {
                let mut h = H;
                h[at] = bad;
                if let Some(j) = also {
                    h[j] = f64::INFINITY;
                }
                let first = h.iter().copied().find(|v| !v.is_finite()).unwrap();
                let mut out = [0.0; 4];
                let mut z = Q;
                for sign in [HeuristicSign::Subtract, HeuristicSign::PaperLiteral] {
                    for err in [
                        informed_scores(&Q, &h, 1.0, sign, &mut out).unwrap_err(),
                        add_heuristic(&mut z, &h, 1.0, sign).unwrap_err(),
                    ] {
                        match err {
                            Error::InvalidParameter { name, value, .. } => {
                                assert_eq!((name, value), ("heuristic", first.to_string()));
                            }
                            other => panic!("{other:?}"),
                        }
                    }
                }
                assert_eq!(z, Q);
            }
        }
    }
}
