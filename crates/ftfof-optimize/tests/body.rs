//! The body-acceleration objectives f_b1 and f_b2 through the FTFOF problem, against
//! independent computations, and the third surrogate of [`SurrogateForces::with_body`].

use ftfof_core::{FootCurve, Objective, Samples};
use ftfof_model::io::ModelManifest;
use ftfof_model::surrogate::Surrogate;
use ftfof_model::train::{LossKind, Normalisation};
use ftfof_model::{Gru, GruWorkspace};
use ftfof_moo::{Evaluation, Matrix, Problem};
use ftfof_optimize::{ForceModel, ForceSeries, FtfofProblem, OptimizeError, SurrogateForces};
use ftfof_profile::builtin;

/// Closed-form stand-ins: F_d = 100·z, F_p = 5 N, and (when `body`) |a_body| = 3 + 40·|v_z| m/s².
struct Toy {
    body: bool,
}

impl ForceModel for Toy {
    fn describe(&self) -> String {
        "toy".into()
    }
    fn predict(&self, batch: &[&Samples], out: &mut ForceSeries) -> Result<(), OptimizeError> {
        let steps = batch.first().map(|s| s.len()).unwrap_or(0);
        out.resize(batch.len(), steps);
        out.resize_body(self.body);
        for (i, s) in batch.iter().enumerate() {
            for k in 0..steps {
                out.detachment_n[i * steps + k] = 100.0 * s.position[k].z;
                out.prepressure_n[i * steps + k] = 5.0;
                if self.body {
                    out.body_mps2[i * steps + k] = 3.0 + 40.0 * s.velocity[k].z.abs();
                }
            }
        }
        Ok(())
    }
}

fn rows(n: usize) -> Matrix {
    let r: Vec<Vec<f64>> = (0..n)
        .map(|r| {
            (0..12)
                .map(|c| ((r * 12 + c) as f64 * 0.618_033_988_75).fract())
                .collect()
        })
        .collect();
    Matrix::from_rows(&r).unwrap()
}

#[test]
fn f_b1_and_f_b2_are_the_whole_series_and_landing_window_maxima() {
    let mut p = builtin("mst-m3f").unwrap();
    p.objectives = vec![
        Objective::MaxDetachmentForce,
        Objective::MaxBodyAcceleration,
        Objective::LandingBodyAcceleration,
    ];
    let toy = Toy { body: true };
    let problem = FtfofProblem::new(&p, &toy).unwrap();
    assert_eq!(problem.objective_codes(), ["f_s1", "f_b1", "f_b2"]);
    let x = rows(6);
    let mut ev = Evaluation::for_problem(&problem, 6);
    problem.evaluate(&x, &mut ev).unwrap();
    // T2 of the profile: detachment + swing durations.
    let d = &p.durations;
    let t2 = d.detachment_s + d.swing_s;
    let mut landing_differs = false;
    for r in 0..6 {
        let s = problem
            .decode_row(x.row(r))
            .unwrap()
            .trajectory
            .sample(p.samples)
            .unwrap();
        let a: Vec<f64> = s.velocity.iter().map(|v| 3.0 + 40.0 * v.z.abs()).collect();
        let whole = a.iter().copied().fold(f64::MIN, f64::max);
        let landing = a
            .iter()
            .zip(&s.t)
            .filter(|(_, t)| **t >= t2 - 1e-12)
            .map(|(v, _)| *v)
            .fold(f64::MIN, f64::max);
        assert!((ev.f.get(r, 1) - whole).abs() <= 1e-12 * whole, "row {r}");
        assert!(
            (ev.f.get(r, 2) - landing).abs() <= 1e-12 * landing,
            "row {r}"
        );
        // The swing's lift is faster than the landing: the window leaves the swing out.
        landing_differs |= landing < whole;
    }
    assert!(
        landing_differs,
        "no row whose landing maximum is below the whole-trial one"
    );
}

#[test]
fn a_body_objective_without_a_body_model_names_what_is_missing() {
    let mut p = builtin("mst-m3f").unwrap();
    p.objectives = vec![
        Objective::MaxDetachmentForce,
        Objective::MaxBodyAcceleration,
    ];
    let toy = Toy { body: false };
    let problem = FtfofProblem::new(&p, &toy).unwrap();
    let mut ev = Evaluation::for_problem(&problem, 2);
    problem.evaluate(&rows(2), &mut ev).unwrap();
    assert!(ev.f.get(0, 1).is_nan());
    let e = problem.first_error().unwrap();
    assert!(e.contains("fb model"), "{e}");
}

fn random_surrogate(seed: u64, target: &str, steps: usize) -> Surrogate {
    let gru = Gru::init(5, 8, seed).unwrap();
    let manifest = ModelManifest::for_trajectory_features(
        target,
        8,
        steps,
        Normalisation {
            input_mean: vec![0.05, 0.02, 0.0, 0.0, 0.5],
            input_std: vec![0.04, 0.02, 0.3, 0.3, 0.3],
            output_mean: 40.0,
            output_std: 20.0,
        },
        LossKind::Mse,
    );
    Surrogate::new(&gru, manifest).unwrap()
}

#[test]
fn the_body_model_predicts_what_it_predicts_alone_and_is_checked_like_the_others() {
    let p = builtin("mst-m3f").unwrap();
    let forces = SurrogateForces::new(
        random_surrogate(1, "detachment", 100),
        random_surrogate(2, "prepressure", 100),
        100,
        1,
    )
    .unwrap()
    .with_body(vec![random_surrogate(3, "body", 100)], 100)
    .unwrap();
    let set = ftfof_profile::sample_climbable(&p, 2, 5, 100_000).unwrap();
    let samples: Vec<Samples> = set
        .trajectories
        .iter()
        .map(|t| p.trajectory(&t.decision).unwrap().sample(100).unwrap())
        .collect();
    let refs: Vec<&Samples> = samples.iter().collect();
    let mut out = ForceSeries::default();
    forces.predict(&refs, &mut out).unwrap();
    assert!(out.has_body());
    let s = &samples[1];
    let xz: Vec<[f64; 2]> = s.position.iter().map(|q| [q.x, q.z]).collect();
    let v: Vec<[f64; 2]> = s.velocity.iter().map(|q| [q.x, q.z]).collect();
    let feats = ftfof_model::features::trajectory_features_vec(&xz, &v).unwrap();
    let mut y = vec![0.0f32; 100];
    forces
        .body_model()
        .unwrap()
        .predict(&feats, 1, 100, &mut y, &mut [GruWorkspace::new()])
        .unwrap();
    let alone: Vec<f64> = y.iter().map(|v| f64::from(*v)).collect();
    assert_eq!(out.member_body(0, 1).unwrap(), alone.as_slice());
    // Without a body model the series carries none.
    let plain = SurrogateForces::new(
        random_surrogate(1, "detachment", 100),
        random_surrogate(2, "prepressure", 100),
        100,
        1,
    )
    .unwrap();
    plain.predict(&refs, &mut out).unwrap();
    assert!(!out.has_body() && out.member_body(0, 0).is_none());
    // One body model per member, on the profile's grid.
    let e = SurrogateForces::new(
        random_surrogate(1, "detachment", 100),
        random_surrogate(2, "prepressure", 100),
        100,
        1,
    )
    .unwrap()
    .with_body(vec![random_surrogate(3, "body", 50)], 100)
    .unwrap_err();
    assert!(e.to_string().contains("trained on 50 time steps"), "{e}");
    let e = plain.with_body(Vec::new(), 100).unwrap_err().to_string();
    assert!(e.contains("as many body-acceleration as F_d models"), "{e}");
}
