//! The redundancy hierarchical strategy (SPEC §7) on hand-built fronts.

use ftfof_moo::Matrix;
use ftfof_moo::rhs::{RhsStop, redundancy_hierarchical_strategy};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn m<const N: usize>(rows: &[[f64; N]]) -> Matrix {
    Matrix::from_rows(rows).unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

#[test]
fn paper_parameters_pick_the_hand_computed_row_cycling_through_columns() {
    let front = m(&[
        [1.0, 5.0, 3.0],
        [2.0, 1.0, 4.0],
        [1.5, 2.0, 1.0],
        [10.0, 0.0, 0.0],
        [1.2, 3.0, 2.0],
    ]);
    let out = redundancy_hierarchical_strategy(&front, 0.9, 0.9).unwrap();
    // Level 0, column 0: V_r = 1 + 9·0.9 = 9.1 removes row 3; α ← 0.9·0.9^0 = 0.9.
    // Level 1, column 1: V_r = 1 + 4·0.9 = 4.6 removes row 0; α ← 0.9·0.9^1 = 0.81.
    // Level 2, column 2: V_r = 1 + 3·0.81 = 3.43 removes row 1; α ← 0.81·0.9^2 = 0.6561.
    // Level 3, column 0 again: V_r = 1.2 + 0.3·0.6561 = 1.39683 removes row 2.
    assert_eq!(out.chosen, 4);
    assert_eq!(out.stop, RhsStop::Converged);
    let l = &out.levels;
    assert_eq!(l.len(), 4);
    let expect = [
        (0, 1.0, 10.0, 9.1, 0.9, vec![0, 1, 2, 4], vec![3]),
        (1, 1.0, 5.0, 4.6, 0.9, vec![1, 2, 4], vec![0]),
        (2, 1.0, 4.0, 3.43, 0.81, vec![2, 4], vec![1]),
        (0, 1.2, 1.5, 1.39683, 0.6561, vec![4], vec![2]),
    ];
    for (i, (col, mi, ma, vr, alpha, kept, removed)) in expect.into_iter().enumerate() {
        assert_eq!(l[i].level, i);
        assert_eq!(l[i].column, col, "level {i}");
        assert!(close(l[i].v_mi, mi) && close(l[i].v_ma, ma), "level {i}");
        assert!(close(l[i].v_r, vr), "level {i}: V_r {}", l[i].v_r);
        assert!(close(l[i].alpha, alpha), "level {i}: alpha {}", l[i].alpha);
        assert_eq!(l[i].kept, kept, "level {i}");
        assert_eq!(l[i].removed, removed, "level {i}");
    }
}

#[test]
fn alpha_and_beta_change_the_pick() {
    // A tighter band on the first objective keeps only the best f1.
    let front = m(&[[1.0, 9.0], [1.5, 1.0], [3.0, 0.5]]);
    // α = 0.9: V_r = 1 + 2·0.9 = 2.8 keeps rows 0, 1; then column 1: 1 + 8·0.9 = 8.2 keeps 1.
    let out = redundancy_hierarchical_strategy(&front, 0.9, 0.9).unwrap();
    assert_eq!(out.chosen, 1);
    // α = 0.2: V_r = 1 + 2·0.2 = 1.4 keeps only row 0.
    let out = redundancy_hierarchical_strategy(&front, 0.2, 0.9).unwrap();
    assert_eq!(out.chosen, 0);
    assert_eq!(out.levels.len(), 1);
}

#[test]
fn exact_ties_end_with_the_lexicographic_tie_break() {
    // Rows 0 and 1 are identical; row 2 is removed at level 0, then a full cycle (levels 1
    // and 2) removes nothing and the lowest-index identical row is taken.
    let front = m(&[[1.0, 2.0], [1.0, 2.0], [3.0, 0.0]]);
    let out = redundancy_hierarchical_strategy(&front, 0.9, 0.9).unwrap();
    assert_eq!(out.chosen, 0);
    assert_eq!(out.stop, RhsStop::TieBreak);
    assert_eq!(out.levels.len(), 3);
    assert_eq!(out.levels[0].removed, vec![2]);
    assert!(out.levels[1].removed.is_empty() && out.levels[2].removed.is_empty());
    assert_eq!(out.levels[2].column, 0);

    // A tie at the minimum of the first column is resolved by the next column.
    let front = m(&[[1.0, 5.0], [1.0, 2.0], [4.0, 0.0]]);
    let out = redundancy_hierarchical_strategy(&front, 0.9, 0.9).unwrap();
    assert_eq!(out.chosen, 1);
    assert_eq!(out.stop, RhsStop::Converged);

    // All rows identical: nothing is ever removed.
    let front = m(&[[2.0, 2.0, 2.0]; 4]);
    let out = redundancy_hierarchical_strategy(&front, 0.5, 0.5).unwrap();
    assert_eq!(
        (out.chosen, out.stop, out.levels.len()),
        (0, RhsStop::TieBreak, 3)
    );
}

#[test]
fn single_row_front_is_returned_without_levels() {
    let out = redundancy_hierarchical_strategy(&m(&[[3.0, 1.0]]), 0.9, 0.9).unwrap();
    assert_eq!((out.chosen, out.stop), (0, RhsStop::SingleRow));
    assert!(out.levels.is_empty());
}

#[test]
fn m_never_empties_and_keeps_each_column_minimum() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for _ in 0..300 {
        let rows = rng.random_range(1..60usize);
        let cols = rng.random_range(1..6usize);
        let data: Vec<f64> = (0..rows * cols)
            .map(|_| (rng.random::<f64>() * 10.0).round() / 2.0) // coarse grid: many ties
            .collect();
        let front = Matrix::new(rows, cols, data).unwrap();
        let alpha = rng.random_range(0.01..0.99);
        let beta = rng.random_range(0.01..0.99);
        let out = redundancy_hierarchical_strategy(&front, alpha, beta).unwrap();
        let mut m: Vec<usize> = (0..rows).collect();
        for level in &out.levels {
            assert!(!level.kept.is_empty());
            let col_min = m
                .iter()
                .map(|&r| front.get(r, level.column))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(level.v_mi, col_min);
            assert!(
                level
                    .kept
                    .iter()
                    .any(|&r| front.get(r, level.column) == col_min)
            );
            assert_eq!(level.kept.len() + level.removed.len(), m.len());
            m = level.kept.clone();
        }
        assert!(m.contains(&out.chosen));
    }
}

#[test]
fn invalid_parameters_and_fronts_are_errors() {
    let front = m(&[[1.0, 2.0], [2.0, 1.0]]);
    for a in [0.0, 1.0, -0.5, 1.5, f64::NAN] {
        let err = redundancy_hierarchical_strategy(&front, a, 0.9).unwrap_err();
        assert!(err.to_string().contains("alpha"), "{err}");
        let err = redundancy_hierarchical_strategy(&front, 0.9, a).unwrap_err();
        assert!(err.to_string().contains("beta"), "{err}");
    }
    assert!(redundancy_hierarchical_strategy(&Matrix::zeros(0, 3), 0.9, 0.9).is_err());
    assert!(redundancy_hierarchical_strategy(&Matrix::zeros(3, 0), 0.9, 0.9).is_err());
    let err = redundancy_hierarchical_strategy(&m(&[[1.0, f64::NAN]]), 0.9, 0.9).unwrap_err();
    assert!(err.to_string().contains("row 0, column 1"), "{err}");
}
