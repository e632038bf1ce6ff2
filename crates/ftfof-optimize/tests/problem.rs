//! The FTFOF problem against independent computations, and a short NSGA-II + RHS run.

use ftfof_core::objectives::{
    adhesion_path_length, jitter, max_detachment_force, prepressure_error,
};
use ftfof_core::{FootCurve, Samples};
use ftfof_model::io::ModelManifest;
use ftfof_model::surrogate::Surrogate;
use ftfof_model::train::{LossKind, Normalisation};
use ftfof_model::{Gru, GruWorkspace};
use ftfof_moo::{
    Evaluation, Matrix, NoCallback, Nsga2, Nsga2Params, Problem, Termination, minimize,
};
use ftfof_optimize::{
    ForceModel, ForceSeries, FtfofProblem, OptimizeError, SurrogateForces, select,
};
use ftfof_profile::builtin;

/// A closed-form stand-in for the force models: F_d follows the lift height (so minimising
/// max F_d minimises the apex), F_p overshoots a = 5 N with the landing speed.
struct ToyForces;

impl ForceModel for ToyForces {
    fn describe(&self) -> String {
        "toy".into()
    }
    fn predict(&self, batch: &[&Samples], out: &mut ForceSeries) -> Result<(), OptimizeError> {
        let steps = batch.first().map(|s| s.len()).unwrap_or(0);
        out.resize(batch.len(), steps);
        for (i, s) in batch.iter().enumerate() {
            for k in 0..steps {
                out.detachment_n[i * steps + k] = 100.0 * s.position[k].z.max(0.0);
                out.prepressure_n[i * steps + k] = 5.0 + 2.0 * s.velocity[k].z.abs();
            }
        }
        Ok(())
    }
}

/// `n` rows of the unit cube on a golden-ratio sequence: spread out, reproducible.
fn golden_rows(n: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|r| {
            (0..12)
                .map(|c| ((r * 12 + c) as f64 * 0.618_033_988_75).fract())
                .collect()
        })
        .collect()
}

#[test]
fn objectives_and_constraints_match_independent_computation() {
    let p = builtin("mst-m3f").unwrap();
    let problem = FtfofProblem::new(&p, &ToyForces).unwrap();
    assert_eq!(problem.n_var(), 12);
    assert_eq!(problem.n_obj(), 5);
    assert_eq!(problem.n_ieq_constr(), 8); // 6 curve constraints + joint_limits.position and .rate
    assert_eq!(problem.n_eq_constr(), 1);
    let rows = golden_rows(7);
    let x = Matrix::from_rows(&rows).unwrap();
    let mut ev = Evaluation::for_problem(&problem, 7);
    problem.evaluate(&x, &mut ev).unwrap();
    for r in 0..7 {
        let d = problem.decode_row(x.row(r)).unwrap();
        let s = d.trajectory.sample(100).unwrap();
        let fd: Vec<f64> = s.position.iter().map(|q| 100.0 * q.z.max(0.0)).collect();
        let fp: Vec<f64> = s.velocity.iter().map(|v| 5.0 + 2.0 * v.z.abs()).collect();
        let expect = [
            max_detachment_force(&fd).unwrap(),
            prepressure_error(&fp, 5.0).unwrap(),
            jitter(&fd, 3.0).unwrap(),
            fd.iter().sum::<f64>() / 100.0,
            adhesion_path_length(&d.trajectory),
        ];
        for (k, e) in expect.iter().enumerate() {
            assert!(
                (ev.f.get(r, k) - e).abs() <= 1e-12 * e.abs().max(1.0),
                "row {r} objective {k}: {} vs {e}",
                ev.f.get(r, k)
            );
        }
        let cv = p.constraints.evaluate(&d.trajectory, &s).unwrap();
        assert_eq!(ev.g.row(r), cv.g.as_slice());
        assert_eq!(ev.h.row(r), cv.h.as_slice());
    }
}

/// Bit patterns of a matrix (NaN-aware equality).
fn bits(m: &Matrix) -> Vec<u64> {
    m.as_slice().iter().map(|v| v.to_bits()).collect()
}

#[test]
fn the_row_loop_gives_the_same_bits_on_any_thread_count() {
    let p = builtin("mst-m3f").unwrap();
    // Rows that fail to decode or break constraints as well as good ones (the unit cube's
    // corners and a golden-ratio spread), more than enough for several chunks per thread.
    let mut rows = golden_rows(150);
    rows.push(vec![0.0; 12]);
    rows.push(vec![1.0; 12]);
    let x = Matrix::from_rows(&rows).unwrap();
    let run = |threads: usize| {
        let problem = FtfofProblem::new(&p, &ToyForces)
            .unwrap()
            .with_threads(threads);
        let mut ev = Evaluation::for_problem(&problem, rows.len());
        problem.evaluate(&x, &mut ev).unwrap();
        // A second call on the same problem reuses the scratch: still the same.
        let mut again = Evaluation::for_problem(&problem, rows.len());
        problem.evaluate(&x, &mut again).unwrap();
        assert_eq!(bits(&ev.f), bits(&again.f));
        (bits(&ev.f), bits(&ev.g), bits(&ev.h), problem.first_error())
    };
    let one = run(1);
    // Some rows are infeasible through the joint limits, so the check runs on every thread.
    assert!(
        one.1.iter().any(|b| f64::from_bits(*b) > 0.0),
        "no violated constraint"
    );
    for threads in [2, 3, 8] {
        assert_eq!(run(threads), one, "{threads} threads");
    }
}

#[test]
fn mstq_optimises_only_its_free_variables() {
    let q = builtin("mst-q").unwrap();
    let problem = FtfofProblem::new(&q, &ToyForces).unwrap();
    assert_eq!(problem.free_variables(), &[6, 7, 8, 9, 10, 11]);
    assert_eq!(problem.n_var(), 6);
    let d = problem.decode_row(&[0.5; 6]).unwrap();
    assert_eq!(&d.decision.0[..3], &[0.0, 0.0, 0.0]);
    assert_eq!(d.decision.0[3], 0.065);
    assert!(problem.decode_row(&[0.5; 5]).is_err());
}

#[test]
fn nsga2_lowers_the_apex_and_rhs_picks_a_feasible_trajectory() {
    let p = builtin("mst-m3f").unwrap();
    let problem = FtfofProblem::new(&p, &ToyForces).unwrap();
    let alg = Nsga2::with_params(Nsga2Params {
        pop_size: 40,
        ..Nsga2Params::default()
    });
    let res = minimize(&problem, &alg, Termination::NGen(40), 3, NoCallback).unwrap();
    assert!(res.feasible, "no feasible trajectory found");
    // Under the toy model f_s1 = 100 · max z; the climbable set's median apex is far higher.
    let best_f1 = res.f.column(0).into_iter().fold(f64::INFINITY, f64::min);
    let set = ftfof_profile::sample_climbable(&p, 100, 1, 100_000).unwrap();
    let mut apex: Vec<f64> = set
        .trajectories
        .iter()
        .map(|t| {
            p.trajectory(&t.decision)
                .unwrap()
                .sample(100)
                .unwrap()
                .max_z()
        })
        .collect();
    apex.sort_by(f64::total_cmp);
    assert!(
        best_f1 < 0.6 * 100.0 * apex[50],
        "best f_s1 {best_f1} vs median random {}",
        100.0 * apex[50]
    );
    let sel = select(&p, &res.x, &res.f, 0.9, 0.9).unwrap();
    assert_eq!(sel.objectives, res.f.row(sel.row));
    assert!(!sel.rhs.levels.is_empty() || res.f.rows() == 1);
    // The chosen decision vector meets every rule and constraint of the profile.
    p.policy.encode(&sel.decision, 1e-12).unwrap();
    let tr = p.trajectory(&sel.decision).unwrap();
    assert!(p.check(&tr).unwrap().1.is_feasible());
}

fn random_surrogate(seed: u64, target: &str) -> Surrogate {
    let gru = Gru::init(5, 8, seed).unwrap();
    let manifest = ModelManifest::for_trajectory_features(
        target,
        8,
        100,
        Normalisation {
            input_mean: vec![0.05, 0.02, 0.0, 0.0, 0.5],
            input_std: vec![0.04, 0.02, 0.3, 0.3, 0.3],
            output_mean: 3.0,
            output_std: 2.0,
        },
        LossKind::Mse,
    );
    Surrogate::new(&gru, manifest).unwrap()
}

#[test]
fn surrogate_pair_predicts_what_each_model_predicts() {
    let p = builtin("mst-m3f").unwrap();
    let forces = SurrogateForces::new(
        random_surrogate(1, "detachment"),
        random_surrogate(2, "prepressure"),
        100,
        2,
    )
    .unwrap();
    let set = ftfof_profile::sample_climbable(&p, 3, 5, 100_000).unwrap();
    let samples: Vec<Samples> = set
        .trajectories
        .iter()
        .map(|t| p.trajectory(&t.decision).unwrap().sample(100).unwrap())
        .collect();
    let refs: Vec<&Samples> = samples.iter().collect();
    let mut out = ForceSeries::default();
    forces.predict(&refs, &mut out).unwrap();
    assert_eq!(out.detachment_n.len(), 300);
    // Each model alone on one trajectory gives the same series.
    let s = &samples[1];
    let xz: Vec<[f64; 2]> = s.position.iter().map(|q| [q.x, q.z]).collect();
    let v: Vec<[f64; 2]> = s.velocity.iter().map(|q| [q.x, q.z]).collect();
    let feats = ftfof_model::features::trajectory_features_vec(&xz, &v).unwrap();
    let mut y = vec![0.0f32; 100];
    forces
        .detachment_model()
        .predict(&feats, 1, 100, &mut y, &mut [GruWorkspace::new()])
        .unwrap();
    let got: Vec<f64> = y.iter().map(|v| f64::from(*v)).collect();
    assert_eq!(out.detachment(1), got.as_slice());
    assert_ne!(out.detachment(1), out.prepressure(1));
    // A model trained on another grid is refused with the fix in the message.
    let e = SurrogateForces::new(
        random_surrogate(1, "detachment"),
        random_surrogate(2, "prepressure"),
        200,
        1,
    )
    .unwrap_err();
    assert!(e.to_string().contains("trained on 100 time steps"), "{e}");
}

/// Two ensemble members: member m predicts F_d = (1 + m)·100·z, both the same F_p.
struct ToyEnsemble;

impl ForceModel for ToyEnsemble {
    fn describe(&self) -> String {
        "toy ensemble".into()
    }
    fn predict(&self, batch: &[&Samples], out: &mut ForceSeries) -> Result<(), OptimizeError> {
        let steps = batch.first().map(|s| s.len()).unwrap_or(0);
        let b = batch.len();
        out.resize_members(2, b, steps);
        for m in 0..2 {
            for (i, s) in batch.iter().enumerate() {
                for k in 0..steps {
                    let at = (m * b + i) * steps + k;
                    out.detachment_n[at] = (1 + m) as f64 * 100.0 * s.position[k].z.max(0.0);
                    out.prepressure_n[at] = 5.0 + 2.0 * s.velocity[k].z.abs();
                }
            }
        }
        Ok(())
    }
}

fn m3f_with(replacement: &str) -> ftfof_profile::Profile {
    let text = ftfof_profile::builtin_text("mst-m3f")
        .unwrap()
        .replace("kappa = 1.0", replacement);
    ftfof_profile::Profile::from_toml(&text, ftfof_profile::ProfileOrigin::File("t.toml".into()))
        .unwrap()
}

#[test]
fn ensemble_objectives_are_mean_plus_kappa_spread_of_the_members() {
    let p = m3f_with("kappa = 2.0");
    let problem = FtfofProblem::new(&p, &ToyEnsemble).unwrap();
    let rows = golden_rows(4);
    let x = Matrix::from_rows(&rows).unwrap();
    let mut ev = Evaluation::for_problem(&problem, 4);
    problem.evaluate(&x, &mut ev).unwrap();
    for r in 0..4 {
        let d = problem.decode_row(x.row(r)).unwrap();
        let s = d.trajectory.sample(100).unwrap();
        let fd: Vec<f64> = s.position.iter().map(|q| 100.0 * q.z.max(0.0)).collect();
        // Member values a and 2a: mean 1.5a, sample standard deviation a/√2.
        let a = max_detachment_force(&fd).unwrap();
        let expect_fs1 = 1.5 * a + 2.0 * a / 2f64.sqrt();
        assert!((ev.f.get(r, 0) - expect_fs1).abs() < 1e-9 * a.max(1.0));
        // f_s3 (pre-pressure) is the same for both members: no spread, no penalty.
        let fp: Vec<f64> = s.velocity.iter().map(|v| 5.0 + 2.0 * v.z.abs()).collect();
        assert!((ev.f.get(r, 1) - prepressure_error(&fp, 5.0).unwrap()).abs() < 1e-12);
        // f_s5 does not depend on the forces.
        assert_eq!(ev.f.get(r, 4), adhesion_path_length(&d.trajectory));
    }
}

#[test]
fn surrogate_ensemble_stacks_each_members_prediction() {
    let p = builtin("mst-m3f").unwrap();
    let single = SurrogateForces::new(
        random_surrogate(3, "detachment"),
        random_surrogate(4, "prepressure"),
        100,
        1,
    )
    .unwrap();
    let ensemble = SurrogateForces::ensemble(
        vec![
            random_surrogate(1, "detachment"),
            random_surrogate(3, "detachment"),
        ],
        vec![
            random_surrogate(2, "prepressure"),
            random_surrogate(4, "prepressure"),
        ],
        100,
        2,
    )
    .unwrap();
    assert_eq!(ensemble.members(), 2);
    let set = ftfof_profile::sample_climbable(&p, 2, 9, 100_000).unwrap();
    let samples: Vec<Samples> = set
        .trajectories
        .iter()
        .map(|t| p.trajectory(&t.decision).unwrap().sample(100).unwrap())
        .collect();
    let refs: Vec<&Samples> = samples.iter().collect();
    let (mut a, mut b) = (ForceSeries::default(), ForceSeries::default());
    single.predict(&refs, &mut a).unwrap();
    ensemble.predict(&refs, &mut b).unwrap();
    assert_eq!(b.members, 2);
    for i in 0..2 {
        assert_eq!(b.member_detachment(1, i), a.detachment(i));
        assert_eq!(b.member_prepressure(1, i), a.prepressure(i));
        assert_ne!(b.member_detachment(0, i), a.detachment(i));
        let [fd_mean, fd_spread, _, _] = b.mean_and_spread(i);
        for k in 0..100 {
            let (u, v) = (b.member_detachment(0, i)[k], b.member_detachment(1, i)[k]);
            assert!((fd_mean[k] - (u + v) / 2.0).abs() < 1e-12);
            assert!((fd_spread[k] - (u - v).abs() / 2f64.sqrt()).abs() < 1e-12);
        }
    }
    let e = SurrogateForces::ensemble(vec![random_surrogate(1, "detachment")], vec![], 100, 1)
        .unwrap_err();
    assert!(e.to_string().contains("as many F_d as F_p"), "{e}");
}

#[test]
fn data_distance_constraint_is_the_nearest_training_curve_minus_the_bound() {
    use ftfof_model::coverage::TrainingCurves;
    let p = m3f_with("kappa = 1.0\nmax_data_distance_m = 0.002");
    let set = ftfof_profile::sample_climbable(&p, 5, 11, 100_000).unwrap();
    let train: Vec<Samples> = set
        .trajectories
        .iter()
        .map(|t| p.trajectory(&t.decision).unwrap().sample(100).unwrap())
        .collect();
    let mut feats = Vec::new();
    for s in &train {
        let xz: Vec<[f64; 2]> = s.position.iter().map(|q| [q.x, q.z]).collect();
        let v: Vec<[f64; 2]> = s.velocity.iter().map(|q| [q.x, q.z]).collect();
        feats.extend(ftfof_model::features::trajectory_features_vec(&xz, &v).unwrap());
    }
    let ids = (0..5).map(|i| format!("t{i}")).collect();
    let curves = TrainingCurves::from_features(&feats, 5, 100, 5, ids).unwrap();
    let problem = FtfofProblem::new(&p, &ToyForces)
        .unwrap()
        .with_training_curves(&curves)
        .unwrap();
    assert_eq!(problem.n_ieq_constr(), 9);
    assert_eq!(problem.inequality_names().last().unwrap(), "data_distance");
    // Row 0 is training trajectory 2 itself; rows 1..4 are elsewhere in the cube.
    let mut rows = vec![problem.row_of_unit(&set.trajectories[2].unit)];
    rows.extend(golden_rows(4).into_iter().skip(1));
    let x = Matrix::from_rows(&rows).unwrap();
    let mut ev = Evaluation::for_problem(&problem, 4);
    problem.evaluate(&x, &mut ev).unwrap();
    for r in 0..4 {
        let s = problem
            .decode_row(x.row(r))
            .unwrap()
            .trajectory
            .sample(100)
            .unwrap();
        // Brute force, in f32 like the stored curves.
        let brute = train
            .iter()
            .map(|t| {
                let ss: f64 = t
                    .position
                    .iter()
                    .zip(&s.position)
                    .map(|(a, b)| {
                        let dx = f64::from(a.x as f32) - b.x;
                        let dz = f64::from(a.z as f32) - b.z;
                        dx * dx + dz * dz
                    })
                    .sum();
                (ss / 100.0).sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        let g = ev.g.get(r, 8);
        assert!(
            (g - (brute - 0.002)).abs() < 1e-12,
            "row {r}: {g} vs {}",
            brute - 0.002
        );
        assert_eq!(
            problem.data_distance(&s).unwrap().unwrap().rms_m,
            brute,
            "row {r}"
        );
        if r == 0 {
            assert!(brute < 1e-7, "{brute}");
        }
    }
    // As an objective: one more column, last, the distance itself.
    let as_objective = m3f_with("kappa = 1.0\ndata_distance_objective = true");
    let problem_o = FtfofProblem::new(&as_objective, &ToyForces)
        .unwrap()
        .with_training_curves(&curves)
        .unwrap();
    assert_eq!(problem_o.n_obj(), 6);
    assert_eq!(problem_o.n_ieq_constr(), 8);
    assert_eq!(problem_o.objective_codes().last().unwrap(), "data_distance");
    let mut ev_o = Evaluation::for_problem(&problem_o, 4);
    problem_o.evaluate(&x, &mut ev_o).unwrap();
    for r in 0..4 {
        // (g = d − 0.002 rounds: compare to its last bits.)
        assert!((ev_o.f.get(r, 5) - (ev.g.get(r, 8) + 0.002)).abs() < 1e-15);
        assert_eq!(&ev_o.f.row(r)[..5], &ev.f.row(r)[..5]);
    }
    // Without the bound the distance is reported but not constrained.
    let free = builtin("mst-m3f").unwrap();
    let problem = FtfofProblem::new(&free, &ToyForces)
        .unwrap()
        .with_training_curves(&curves)
        .unwrap();
    assert_eq!(problem.n_ieq_constr(), 8);
}

#[test]
fn failure_guard_is_a_nearest_neighbour_test_against_failed_trajectories() {
    use ftfof_model::coverage::TrainingCurves;
    let p = m3f_with("kappa = 1.0\nfailure_guard = true");
    let set = ftfof_profile::sample_climbable(&p, 4, 21, 100_000).unwrap();
    let curves_of = |idx: &[usize]| {
        let mut feats = Vec::new();
        for &i in idx {
            let s = p
                .trajectory(&set.trajectories[i].decision)
                .unwrap()
                .sample(100)
                .unwrap();
            let xz: Vec<[f64; 2]> = s.position.iter().map(|q| [q.x, q.z]).collect();
            let v: Vec<[f64; 2]> = s.velocity.iter().map(|q| [q.x, q.z]).collect();
            feats.extend(ftfof_model::features::trajectory_features_vec(&xz, &v).unwrap());
        }
        let ids = idx.iter().map(|i| format!("t{i}")).collect();
        TrainingCurves::from_features(&feats, idx.len(), 100, 5, ids).unwrap()
    };
    let (valid, failed) = (curves_of(&[0, 1]), curves_of(&[2, 3]));
    // Failure curves alone do nothing: the test needs the valid ones to compare with.
    let only_failed = FtfofProblem::new(&p, &ToyForces)
        .unwrap()
        .with_failure_curves(&failed)
        .unwrap();
    assert_eq!(only_failed.n_ieq_constr(), 8);
    let problem = FtfofProblem::new(&p, &ToyForces)
        .unwrap()
        .with_training_curves(&valid)
        .unwrap()
        .with_failure_curves(&failed)
        .unwrap();
    assert_eq!(problem.n_ieq_constr(), 9);
    assert_eq!(
        problem.inequality_names().last().unwrap(),
        "failure_nearest"
    );
    let rows: Vec<Vec<f64>> = [1, 2]
        .iter()
        .map(|&i| problem.row_of_unit(&set.trajectories[i].unit))
        .collect();
    let x = Matrix::from_rows(&rows).unwrap();
    let mut ev = Evaluation::for_problem(&problem, 2);
    problem.evaluate(&x, &mut ev).unwrap();
    for (r, (own, other)) in [(&valid, &failed), (&failed, &valid)].iter().enumerate() {
        let s = problem
            .decode_row(x.row(r))
            .unwrap()
            .trajectory
            .sample(100)
            .unwrap();
        let xz: Vec<[f64; 2]> = s.position.iter().map(|q| [q.x, q.z]).collect();
        let (d_own, d_other) = (
            own.nearest(&xz).unwrap().rms_m,
            other.nearest(&xz).unwrap().rms_m,
        );
        assert!(d_own < 1e-7, "row {r} is one of its own curves");
        let expect = if r == 0 {
            d_own - d_other
        } else {
            d_other - d_own
        };
        assert!((ev.g.get(r, 8) - expect).abs() < 1e-12, "row {r}");
    }
    // A trajectory that gave a valid measurement is feasible, a failed one is not.
    assert!(ev.g.get(0, 8) < 0.0 && ev.g.get(1, 8) > 0.0);
}

/// The climbable set and `evaluate` (ftfof-profile) and NSGA-II (ftfof-moo) call the same
/// trajectories feasible: one equality tolerance, pymoo's.
#[test]
fn profile_and_optimiser_share_the_equality_tolerance() {
    assert_eq!(ftfof_profile::EQUALITY_TOLERANCE, ftfof_moo::EQ_TOLERANCE);
    assert_eq!(ftfof_profile::EQUALITY_TOLERANCE, 1e-4);
}

/// The learned detachability constraint is `p_min − P(valid)` from the classifier, last among
/// the inequalities, and `detach_probability` reports the same P.
#[test]
fn detachability_constraint_is_the_threshold_minus_the_classifier_probability() {
    let p = m3f_with("kappa = 1.0");
    let set = ftfof_profile::sample_climbable(&p, 6, 21, 100_000).unwrap();
    let paths: Vec<Vec<[f64; 2]>> = set
        .trajectories
        .iter()
        .map(|t| {
            let s = p.trajectory(&t.decision).unwrap().sample(100).unwrap();
            s.position.iter().map(|q| [q.x, q.z]).collect()
        })
        .collect();
    let c = ftfof_optimize::DetachClassifier::fit(&paths[..3], &paths[3..], 36).unwrap();
    let problem = FtfofProblem::new(&p, &ToyForces)
        .unwrap()
        .with_detach_classifier(&c, 0.8)
        .unwrap();
    assert_eq!(problem.n_ieq_constr(), 9);
    assert_eq!(problem.inequality_names().last().unwrap(), "detachability");
    let rows: Vec<Vec<f64>> = [0, 4]
        .iter()
        .map(|&i| problem.row_of_unit(&set.trajectories[i].unit))
        .collect();
    let x = Matrix::from_rows(&rows).unwrap();
    let mut ev = Evaluation::for_problem(&problem, 2);
    problem.evaluate(&x, &mut ev).unwrap();
    for (r, &i) in [0usize, 4].iter().enumerate() {
        let prob = c.probability(&paths[i]).unwrap();
        assert!((ev.g.get(r, 8) - (0.8 - prob)).abs() < 1e-12, "row {r}");
        let s = problem
            .decode_row(x.row(r))
            .unwrap()
            .trajectory
            .sample(100)
            .unwrap();
        assert!((problem.detach_probability(&s).unwrap().unwrap() - prob).abs() < 1e-12);
    }
    // Bad thresholds and another grid are refused.
    for bad in [0.0, 1.0, f64::NAN] {
        assert!(
            FtfofProblem::new(&p, &ToyForces)
                .unwrap()
                .with_detach_classifier(&c, bad)
                .is_err()
        );
    }
    let short: Vec<Vec<[f64; 2]>> = paths.iter().map(|q| q[..50].to_vec()).collect();
    let c50 = ftfof_optimize::DetachClassifier::fit(&short[..3], &short[3..], 36).unwrap();
    assert!(
        FtfofProblem::new(&p, &ToyForces)
            .unwrap()
            .with_detach_classifier(&c50, 0.8)
            .is_err()
    );
}

/// Counts the rows the force model is asked for.
struct CountingForces(std::sync::atomic::AtomicUsize);

impl ForceModel for CountingForces {
    fn describe(&self) -> String {
        "counting toy".into()
    }
    fn predict(&self, batch: &[&Samples], out: &mut ForceSeries) -> Result<(), OptimizeError> {
        self.0
            .fetch_add(batch.len(), std::sync::atomic::Ordering::Relaxed);
        ToyForces.predict(batch, out)
    }
}

#[test]
fn skipping_the_forces_of_infeasible_rows_changes_no_generation_of_nsga2() {
    let p = builtin("mst-m3f").unwrap();
    let alg = Nsga2::with_params(Nsga2Params {
        pop_size: 40,
        ..Nsga2Params::default()
    });
    let full_forces = CountingForces(Default::default());
    let full = FtfofProblem::new(&p, &full_forces).unwrap();
    let skip_forces = CountingForces(Default::default());
    let skip = FtfofProblem::new(&p, &skip_forces)
        .unwrap()
        .skipping_infeasible_forces();
    // Every generation, not just the end: the populations' X, CV and ranks, and the feasible
    // rows' objectives, bit for bit.
    let mut trace_full = Vec::new();
    let mut trace_skip = Vec::new();
    let snapshot = |st: &ftfof_moo::Nsga2State| {
        let pop = st.pop();
        let feasible_f: Vec<u64> = (0..pop.len())
            .filter(|&i| pop.cv()[i] <= 0.0)
            .flat_map(|i| {
                pop.f()
                    .row(i)
                    .iter()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            })
            .collect();
        (
            pop.x()
                .as_slice()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
            pop.cv().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            pop.rank().to_vec(),
            feasible_f,
        )
    };
    let a = minimize(
        &full,
        &alg,
        Termination::NGen(30),
        5,
        |st: &ftfof_moo::Nsga2State| {
            trace_full.push(snapshot(st));
            ftfof_moo::Control::Continue
        },
    )
    .unwrap();
    let b = minimize(
        &skip,
        &alg,
        Termination::NGen(30),
        5,
        |st: &ftfof_moo::Nsga2State| {
            trace_skip.push(snapshot(st));
            ftfof_moo::Control::Continue
        },
    )
    .unwrap();
    assert_eq!(trace_full.len(), 30);
    assert!(trace_full == trace_skip, "a generation differs");
    assert_eq!(a.x, b.x);
    assert_eq!(a.f, b.f, "the result's objectives differ");
    // The skipped rows are exactly the ones the model was not asked for, and there are some.
    let (evaluated, skipped) = skip.skipped_rows();
    let asked = |f: &CountingForces| f.0.load(std::sync::atomic::Ordering::Relaxed) as u64;
    assert_eq!(full.skipped_rows(), (evaluated, 0));
    assert!(skipped > 0, "no infeasible row in 30 generations");
    assert_eq!(asked(&full_forces) - asked(&skip_forces), skipped);
    // An infeasible row carries the placeholder, finite, objectives.
    let mut out = Evaluation::for_problem(&skip, 64);
    let x = Matrix::from_rows(&golden_rows(64)).unwrap();
    skip.evaluate(&x, &mut out).unwrap();
    let cv = ftfof_moo::constraint_violation(&out.g, &out.h).unwrap();
    let bad = (0..64)
        .find(|&i| cv[i] > 0.0)
        .expect("an infeasible golden row");
    assert!(
        out.f
            .row(bad)
            .iter()
            .all(|&v| v == ftfof_optimize::SKIPPED_OBJECTIVE)
    );
    // And scoring every row again gives it real objectives.
    skip.score_every_row();
    let mut again = Evaluation::for_problem(&skip, 64);
    skip.evaluate(&x, &mut again).unwrap();
    assert!(again.f.row(bad)[0] < 1e6);
}
