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

#[test]
fn objectives_and_constraints_match_independent_computation() {
    let p = builtin("mst-m3f").unwrap();
    let problem = FtfofProblem::new(&p, &ToyForces).unwrap();
    assert_eq!(problem.n_var(), 12);
    assert_eq!(problem.n_obj(), 5);
    assert_eq!(problem.n_ieq_constr(), 6);
    assert_eq!(problem.n_eq_constr(), 1);
    let rows: Vec<Vec<f64>> = (0..7)
        .map(|r| {
            (0..12)
                .map(|c| ((r * 12 + c) as f64 * 0.618_033_988_75).fract())
                .collect()
        })
        .collect();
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
    let sel = select(&problem, &res.x, &res.f, 0.9, 0.9).unwrap();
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
