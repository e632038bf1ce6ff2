//! Unit-level behaviour pinned by pymoo 0.6.2's reference vectors (copied from the project's
//! shared vectors into `tests/fixtures/`).

use ftfof_moo::{
    Matrix, constraint_violation, crowding_distance, non_dominated_sort, ranks, star_coordinates,
};

/// Parses whitespace-separated rows, skipping `#` comments; `inf` is +∞.
fn parse(text: &str) -> Matrix {
    let rows: Vec<Vec<f64>> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            l.split_whitespace()
                .map(|t| match t {
                    "inf" => f64::INFINITY,
                    _ => t.parse().unwrap(),
                })
                .collect()
        })
        .collect();
    Matrix::from_rows(&rows).unwrap()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    if a.is_infinite() || b.is_infinite() {
        return a == b;
    }
    (a - b).abs() <= tol * (1.0 + b.abs())
}

#[test]
fn ranks_and_crowding_match_pymoo() {
    let f = parse(include_str!("fixtures/nds_crowding_input.txt"));
    let expected = parse(include_str!("fixtures/nds_crowding_expected.txt"));
    assert_eq!(f.rows(), 60);
    assert_eq!(expected.rows(), 60);
    let rank = ranks(&f).unwrap();
    let fronts = non_dominated_sort(&f, None).unwrap();
    assert_eq!(fronts.len(), 4);
    let mut crowding = vec![f64::NAN; f.rows()];
    for front in &fronts {
        assert!(front.windows(2).all(|w| w[0] < w[1]), "fronts ascending");
        let sub = f.select_rows(front);
        for (k, cd) in crowding_distance(&sub).unwrap().into_iter().enumerate() {
            crowding[front[k]] = cd;
        }
    }
    for i in 0..f.rows() {
        assert_eq!(rank[i] as f64, expected.get(i, 0), "rank of row {i}");
        assert!(
            close(crowding[i], expected.get(i, 1), 1e-9),
            "crowding of row {i}: {} vs {}",
            crowding[i],
            expected.get(i, 1)
        );
    }
    // The exact duplicates called out in the vector's description (rows 4, 11, 21 counted
    // from 1): identical objectives, different crowding because of the stable sort.
    assert_eq!(f.row(3), f.row(10));
    assert_eq!(f.row(3), f.row(20));
    assert_eq!(crowding[3], f64::INFINITY);
    assert_eq!(crowding[10], 0.0);
    assert!(close(crowding[20], 0.0481993095647, 1e-9));
}

#[test]
fn non_dominated_sort_stops_early() {
    let f = parse(include_str!("fixtures/nds_crowding_input.txt"));
    let all = non_dominated_sort(&f, None).unwrap();
    let first = non_dominated_sort(&f, Some(1)).unwrap();
    assert_eq!(first.len(), 1);
    assert_eq!(first[0], all[0]);
    let n0 = all[0].len();
    let two = non_dominated_sort(&f, Some(n0 + 1)).unwrap();
    assert_eq!(two, all[..2].to_vec());
}

#[test]
fn constraint_violation_matches_pymoo() {
    let g = parse(include_str!("fixtures/cv_input_G.txt"));
    let h = parse(include_str!("fixtures/cv_input_H.txt"));
    let expected = parse(include_str!("fixtures/cv_expected.txt"));
    let cv = constraint_violation(&g, &h).unwrap();
    assert_eq!(cv.len(), 8);
    for (i, &c) in cv.iter().enumerate() {
        assert!(
            (c - expected.get(i, 0)).abs() < 1e-9,
            "row {i}: {c} vs {}",
            expected.get(i, 0)
        );
    }
}

#[test]
fn star_coordinates_match_pymoo() {
    let f = parse(include_str!("fixtures/starcoord_input.txt"));
    let expected = parse(include_str!("fixtures/starcoord_expected.txt"));
    let p = star_coordinates(&f).unwrap();
    assert_eq!(p.len(), 30);
    for (i, xy) in p.iter().enumerate() {
        for (k, &v) in xy.iter().enumerate() {
            assert!(
                (v - expected.get(i, k)).abs() < 1e-9,
                "row {i} coord {k}: {v} vs {}",
                expected.get(i, k)
            );
        }
    }
}

/// Ranks by repeatedly peeling off the non-dominated rows (the definition), for comparison.
fn peeled_ranks(f: &Matrix) -> Vec<usize> {
    let dominates = |a: &[f64], b: &[f64]| {
        a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
    };
    let mut rank = vec![usize::MAX; f.rows()];
    let mut k = 0;
    while rank.contains(&usize::MAX) {
        let left: Vec<usize> = (0..f.rows()).filter(|&i| rank[i] == usize::MAX).collect();
        let front: Vec<usize> = left
            .iter()
            .copied()
            .filter(|&i| !left.iter().any(|&j| dominates(f.row(j), f.row(i))))
            .collect();
        for i in front {
            rank[i] = k;
        }
        k += 1;
    }
    rank
}

#[test]
fn non_dominated_sort_matches_the_definition_on_random_fronts_with_ties() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    for _ in 0..200 {
        let n = rng.random_range(1..80usize);
        let m = rng.random_range(1..6usize);
        let data = (0..n * m)
            .map(|_| rng.random_range(0..5u32) as f64)
            .collect();
        let f = Matrix::new(n, m, data).unwrap();
        assert_eq!(ranks(&f).unwrap(), peeled_ranks(&f));
        for front in non_dominated_sort(&f, None).unwrap() {
            assert!(front.windows(2).all(|w| w[0] < w[1]));
        }
    }
    assert!(non_dominated_sort(&Matrix::from_rows(&[[1.0, f64::NAN]]).unwrap(), None).is_err());
    assert!(
        non_dominated_sort(&Matrix::zeros(0, 2), None)
            .unwrap()
            .is_empty()
    );
}
