//! NSGA-II behaviour: convergence on analytic fronts, constraint handling, determinism,
//! checkpoint/resume, callbacks, seeding, repair, invalid evaluations and error reporting.

use std::sync::Mutex;

use ftfof_moo::problems::{Bnh, Dtlz2, Srn, Zdt1};
use ftfof_moo::{
    Control, EvalError, Evaluation, Matrix, MooError, NoCallback, Nsga2, Nsga2State, Problem,
    Sampling, Termination, Warning, hypervolume, igd, minimize,
};

fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap()
}

#[test]
fn zdt1_converges_to_analytic_front() {
    // pymoo 0.6.2 (pop 100, 200 generations) reaches IGD ≈ 0.005 on ZDT1; a run without
    // working selection or variation stays far above 0.01 (the initial IGD is about 2).
    let p = Zdt1::new(30);
    let res = minimize(&p, &Nsga2::new(), Termination::NGen(200), 1, NoCallback).unwrap();
    assert_eq!(res.n_gen, 200);
    assert_eq!(res.n_evals, 100 + 199 * 100);
    let value = igd(&res.f, &p.pareto_front(100)).unwrap();
    assert!(value < 0.01, "IGD {value}");
    assert!(res.f.rows() >= 90, "front size {}", res.f.rows());
    // Every returned point is feasible and mutually non-dominated.
    assert!(res.feasible);
    assert_eq!(ftfof_moo::ranks(&res.f).unwrap(), vec![0; res.f.rows()]);
}

#[test]
fn constrained_problems_return_feasible_fronts() {
    for (name, problem, reference, pymoo_median) in [
        ("BNH", &Bnh as &dyn Problem, [149.6, 54.6], 6380.05),
        (
            "SRN",
            &Srn as &dyn Problem,
            [231.2115776, -5.958038396],
            24941.4,
        ),
    ] {
        let res = minimize(
            problem,
            &Nsga2::new(),
            Termination::NGen(100),
            3,
            NoCallback,
        )
        .unwrap();
        assert!(res.feasible, "{name}");
        assert!(res.f.rows() > 50, "{name}: front of {}", res.f.rows());
        assert!(res.cv.iter().all(|&c| c == 0.0), "{name}");
        assert!(res.g.as_slice().iter().all(|&g| g <= 0.0), "{name}");
        // After 100 generations the front already covers most of pymoo's 250-generation HV.
        let hv = hypervolume(&res.f, &reference).unwrap();
        assert!(hv > 0.98 * pymoo_median, "{name}: HV {hv}");
    }
}

#[test]
fn dtlz2_solutions_lie_near_the_unit_sphere() {
    let p = Dtlz2::new(10, 3);
    let res = minimize(&p, &Nsga2::new(), Termination::NGen(250), 2, NoCallback).unwrap();
    let norms: Vec<f64> = res
        .f
        .iter_rows()
        .map(|row| row.iter().map(|v| v * v).sum::<f64>().sqrt())
        .collect();
    let mean = norms.iter().sum::<f64>() / norms.len() as f64;
    let max = norms.iter().cloned().fold(0.0, f64::max);
    // ||f|| = 1 + g with g >= 0, so the norm is never below 1. A random population has a mean
    // norm of about 1.67 (E[g] = 8/12); pymoo's NSGA-II ends within about 1 % of the sphere.
    assert!(norms.iter().all(|&n| n >= 1.0 - 1e-12));
    assert!(mean < 1.02, "mean norm {mean}");
    assert!(max < 1.1, "max norm {max}");
    let value = igd(&res.f, &p.pareto_front(12)).unwrap();
    assert!(value < 0.1, "IGD {value}");
}

#[test]
fn same_seed_is_bit_identical_and_seeds_differ() {
    let p = Srn;
    let alg = Nsga2::new().with_pop_size(40);
    let a = minimize(&p, &alg, Termination::NGen(30), 42, NoCallback).unwrap();
    let b = minimize(&p, &alg, Termination::NGen(30), 42, NoCallback).unwrap();
    let c = minimize(&p, &alg, Termination::NGen(30), 43, NoCallback).unwrap();
    assert_eq!(json(&a), json(&b));
    let bits = |m: &Matrix| m.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.pop.x().clone()), bits(&b.pop.x().clone()));
    assert_ne!(json(&a), json(&c));
}

#[test]
fn resumed_checkpoint_continues_identically() {
    let p = Srn;
    let alg = Nsga2::new().with_pop_size(30);
    let full = minimize(&p, &alg, Termination::NGen(25), 9, NoCallback).unwrap();

    let mut state = alg.initialize(&p, 9).unwrap();
    alg.run(&p, &mut state, Termination::NGen(11), NoCallback)
        .unwrap();
    assert_eq!(state.n_gen(), 11);
    let text = json(&state);
    drop(state);
    let mut restored: Nsga2State = serde_json::from_str(&text).unwrap();
    assert_eq!(json(&restored), text);
    let resumed = alg
        .run(&p, &mut restored, Termination::NGen(25), NoCallback)
        .unwrap();
    assert_eq!(json(&resumed), json(&full));

    // A state cannot be resumed with different parameters.
    let other = Nsga2::new().with_pop_size(31);
    let err = other
        .run(&p, &mut restored, Termination::NGen(30), NoCallback)
        .unwrap_err();
    assert!(matches!(err, MooError::StateMismatch(_)), "{err}");
}

#[test]
fn callback_sees_every_generation_and_can_stop() {
    let p = Zdt1::new(5);
    let alg = Nsga2::new().with_pop_size(20);
    let mut seen = Vec::new();
    let res = minimize(&p, &alg, Termination::NGen(8), 0, |s: &Nsga2State| {
        seen.push((s.n_gen(), s.n_evals(), s.pop().len(), s.pop().cv().len()));
        Control::Continue
    })
    .unwrap();
    assert_eq!(res.n_gen, 8);
    let expect: Vec<_> = (1..=8).map(|g| (g, 20 * g, 20, 20)).collect();
    assert_eq!(seen, expect);

    let res = minimize(&p, &alg, Termination::NGen(50), 0, |s: &Nsga2State| {
        if s.n_gen() >= 5 {
            Control::Stop
        } else {
            Control::Continue
        }
    })
    .unwrap();
    assert_eq!(res.n_gen, 5);
    assert_eq!(res.n_evals, 100);

    let res = minimize(&p, &alg, Termination::NEvals(70), 0, NoCallback).unwrap();
    assert_eq!((res.n_gen, res.n_evals), (4, 80));
}

#[test]
fn user_rows_are_deduplicated_and_size_the_first_population() {
    let p = Zdt1::new(3);
    let rows = Matrix::from_rows(&[
        [0.1, 0.2, 0.3],
        [0.5, 0.5, 0.5],
        [0.1, 0.2, 0.3],
        [0.9, 0.0, 1.0],
        [0.2, 0.1, 0.0],
    ])
    .unwrap();
    let alg = Nsga2::new()
        .with_pop_size(10)
        .with_sampling(Sampling::Rows(rows));
    let mut first = None;
    let res = minimize(&p, &alg, Termination::NGen(3), 0, |s: &Nsga2State| {
        if s.n_gen() == 1 {
            first = Some(s.pop().x().clone());
        }
        Control::Continue
    })
    .unwrap();
    let first = first.unwrap();
    assert_eq!(first.rows(), 4);
    assert_eq!(res.n_evals, 4 + 2 * 10);
    assert_eq!(res.pop.len(), 10);
    let mut got: Vec<Vec<f64>> = first.iter_rows().map(|r| r.to_vec()).collect();
    got.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(
        got,
        vec![
            vec![0.1, 0.2, 0.3],
            vec![0.2, 0.1, 0.0],
            vec![0.5, 0.5, 0.5],
            vec![0.9, 0.0, 1.0]
        ]
    );

    let bad = Matrix::from_rows(&[[0.1, 0.2, 0.3], [0.5, 1.5, 0.5]]).unwrap();
    let err = Nsga2::new()
        .with_sampling(Sampling::Rows(bad))
        .initialize(&p, 0)
        .unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("row 1") && msg.contains("variable 1"), "{msg}");
    let wrong = Matrix::from_rows(&[[0.1, 0.2]]).unwrap();
    let err = Nsga2::new()
        .with_sampling(Sampling::Rows(wrong))
        .initialize(&p, 0)
        .unwrap_err();
    assert!(matches!(err, MooError::ShapeMismatch { .. }), "{err}");
}

#[test]
fn repair_runs_on_initial_sample_and_offspring() {
    // Repair enforces x1 >= x0 by sorting each row; every evaluated row must be sorted.
    struct Checked(Zdt1, Mutex<usize>);
    impl Problem for Checked {
        fn n_var(&self) -> usize {
            self.0.n_var()
        }
        fn n_obj(&self) -> usize {
            2
        }
        fn xl(&self) -> Vec<f64> {
            self.0.xl()
        }
        fn xu(&self) -> Vec<f64> {
            self.0.xu()
        }
        fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
            for r in x.iter_rows() {
                if r.windows(2).any(|w| w[0] > w[1]) {
                    return Err(format!("unrepaired row {r:?}").into());
                }
            }
            *self.1.lock().unwrap() += 1;
            self.0.evaluate(x, out)
        }
    }
    let p = Checked(Zdt1::new(4), Mutex::new(0));
    let alg = Nsga2::new()
        .with_pop_size(20)
        .with_repair(|x: &mut Matrix| {
            for i in 0..x.rows() {
                x.row_mut(i).sort_by(f64::total_cmp);
            }
        });
    let res = minimize(&p, &alg, Termination::NGen(10), 4, NoCallback).unwrap();
    assert_eq!(*p.1.lock().unwrap(), 10, "one batched call per generation");
    assert_eq!(res.n_gen, 10);

    // A repair that leaves the box is reported, naming the row and variable.
    let alg = Nsga2::new().with_repair(|x: &mut Matrix| x.set(0, 2, 7.0));
    let err = alg.initialize(&Zdt1::new(4), 0).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("repair output") && msg.contains("variable 2"),
        "{msg}"
    );
}

/// A problem whose feasible region is a disc of radius 0.02 around (0.9, 0.9); random samples
/// almost never land in it.
struct Needle;
impl Problem for Needle {
    fn n_var(&self) -> usize {
        2
    }
    fn n_obj(&self) -> usize {
        2
    }
    fn n_ieq_constr(&self) -> usize {
        1
    }
    fn xl(&self) -> Vec<f64> {
        vec![0.0, 0.0]
    }
    fn xu(&self) -> Vec<f64> {
        vec![1.0, 1.0]
    }
    fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
        for i in 0..x.rows() {
            let (a, b) = (x.get(i, 0), x.get(i, 1));
            out.f.set(i, 0, a);
            out.f.set(i, 1, b);
            out.g.set(
                i,
                0,
                (a - 0.9).powi(2) + (b - 0.9).powi(2) - 0.02f64.powi(2),
            );
        }
        Ok(())
    }
}

#[test]
fn infeasible_start_ends_feasible() {
    let alg = Nsga2::new().with_pop_size(50);
    let mut feasible_at_start = None;
    let res = minimize(&Needle, &alg, Termination::NGen(60), 5, |s: &Nsga2State| {
        if s.n_gen() == 1 {
            feasible_at_start = Some(s.pop().n_feasible());
            // Nothing feasible: the result so far is the single least-violating individual.
            let r = s.result();
            assert!(!r.feasible && r.f.rows() == 1);
            let min_cv = s.pop().cv().iter().cloned().fold(f64::INFINITY, f64::min);
            assert_eq!(r.cv[0], min_cv);
            // Infeasible individuals are kept sorted by CV and carry no rank.
            assert!(s.pop().cv().windows(2).all(|w| w[0] <= w[1]));
            assert!(s.pop().rank().iter().all(Option::is_none));
        }
        Control::Continue
    })
    .unwrap();
    assert_eq!(feasible_at_start, Some(0));
    assert!(res.feasible);
    assert!(res.pop.n_feasible() == 50);
    for r in res.x.iter_rows() {
        assert!((r[0] - 0.9).powi(2) + (r[1] - 0.9).powi(2) <= 0.02f64.powi(2));
    }
}

/// Objectives are NaN on half the box (and left unset on a further strip).
struct Holes;
impl Problem for Holes {
    fn n_var(&self) -> usize {
        3
    }
    fn n_obj(&self) -> usize {
        2
    }
    fn xl(&self) -> Vec<f64> {
        vec![0.0; 3]
    }
    fn xu(&self) -> Vec<f64> {
        vec![1.0; 3]
    }
    fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
        Zdt1::new(3).evaluate(x, out)?;
        for i in 0..x.rows() {
            if x.get(i, 1) > 0.5 {
                out.f.set(i, 1, f64::NAN);
            }
            if x.get(i, 2) > 0.9 {
                out.f.set(i, 0, f64::INFINITY);
            }
        }
        Ok(())
    }
}

#[test]
fn nan_objectives_are_infeasible_with_a_warning() {
    let res = minimize(
        &Holes,
        &Nsga2::new().with_pop_size(30),
        Termination::NGen(20),
        1,
        NoCallback,
    )
    .unwrap();
    assert!(res.feasible);
    assert!(res.f.as_slice().iter().all(|v| v.is_finite()));
    assert!(
        res.warnings
            .iter()
            .any(|w| matches!(w, Warning::InvalidEvaluations { n_gen: 1, rows } if *rows > 0)),
        "{:?}",
        res.warnings
    );
    let text = res.warnings[0].to_string();
    assert!(
        text.contains("generation 1") && text.contains("infeasible"),
        "{text}"
    );
}

#[test]
fn equality_constraints_use_the_pymoo_tolerance() {
    struct Eq;
    impl Problem for Eq {
        fn n_var(&self) -> usize {
            2
        }
        fn n_obj(&self) -> usize {
            2
        }
        fn n_eq_constr(&self) -> usize {
            1
        }
        fn xl(&self) -> Vec<f64> {
            vec![0.0, 0.0]
        }
        fn xu(&self) -> Vec<f64> {
            vec![1.0, 1.0]
        }
        fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
            for i in 0..x.rows() {
                let (a, b) = (x.get(i, 0), x.get(i, 1));
                out.f.set(i, 0, a);
                out.f.set(i, 1, 1.0 - a + b);
                out.h.set(i, 0, b - 0.3);
            }
            Ok(())
        }
    }
    let res = minimize(
        &Eq,
        &Nsga2::new().with_pop_size(40),
        Termination::NGen(80),
        2,
        NoCallback,
    )
    .unwrap();
    assert!(res.feasible);
    for i in 0..res.h.rows() {
        assert!(res.h.get(i, 0).abs() <= 1e-4, "h = {}", res.h.get(i, 0));
    }
}

struct BadBounds(Vec<f64>, Vec<f64>);
impl Problem for BadBounds {
    fn n_var(&self) -> usize {
        2
    }
    fn n_obj(&self) -> usize {
        1
    }
    fn xl(&self) -> Vec<f64> {
        self.0.clone()
    }
    fn xu(&self) -> Vec<f64> {
        self.1.clone()
    }
    fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
        if x.get(0, 0) > 2.0 {
            return Err("boom".into());
        }
        *out = Evaluation {
            f: Matrix::zeros(1, 1),
            g: out.g.clone(),
            h: out.h.clone(),
        };
        Ok(())
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let alg = Nsga2::new();
    let err = alg
        .initialize(&BadBounds(vec![0.0, 2.0], vec![1.0, 1.0]), 0)
        .unwrap_err();
    assert!(
        matches!(err, MooError::InvalidBounds { index: 1, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("variable 1"));
    let err = alg
        .initialize(&BadBounds(vec![0.0], vec![1.0, 1.0]), 0)
        .unwrap_err();
    assert!(err.to_string().contains("xl"), "{err}");
    let err = alg
        .initialize(&BadBounds(vec![0.0, f64::NAN], vec![1.0, 1.0]), 0)
        .unwrap_err();
    assert!(matches!(err, MooError::InvalidBounds { .. }), "{err}");
    // The problem replaced F by a 1 x 1 matrix for a batch of 100 rows.
    let err = alg
        .initialize(&BadBounds(vec![0.0, 0.0], vec![1.0, 1.0]), 0)
        .unwrap_err();
    assert!(err.to_string().contains("evaluation output F"), "{err}");
    // Errors from the problem come back wrapped.
    let err = alg
        .initialize(&BadBounds(vec![3.0, 0.0], vec![4.0, 1.0]), 0)
        .unwrap_err();
    assert!(matches!(err, MooError::Evaluation(_)) && err.to_string().contains("boom"));
    // Parameters.
    let err = minimize(&Zdt1::new(3), &alg, Termination::NGen(0), 0, NoCallback).unwrap_err();
    assert!(err.to_string().contains("n_gen"), "{err}");
    let err = Nsga2::new()
        .with_pop_size(0)
        .initialize(&Zdt1::new(3), 0)
        .unwrap_err();
    assert!(err.to_string().contains("pop_size"), "{err}");
    let mut params = ftfof_moo::Nsga2Params::default();
    params.sbx.prob = 1.5;
    let err = Nsga2::with_params(params)
        .initialize(&Zdt1::new(3), 0)
        .unwrap_err();
    assert!(err.to_string().contains("sbx.prob"), "{err}");
}

#[test]
fn population_rank_and_crowding_follow_survival() {
    let p = Zdt1::new(10);
    let mut state = Nsga2::new().with_pop_size(50).initialize(&p, 3).unwrap();
    let alg = Nsga2::new().with_pop_size(50);
    alg.run(&p, &mut state, Termination::NGen(5), NoCallback)
        .unwrap();
    let pop = state.pop();
    // Survivors come front by front.
    let ranks: Vec<usize> = pop.rank().iter().map(|r| r.unwrap()).collect();
    assert!(ranks.windows(2).all(|w| w[0] <= w[1]), "{ranks:?}");
    let recomputed = ftfof_moo::ranks(pop.f()).unwrap();
    // Ranks among survivors equal ranks recomputed on the survivors for the first front.
    for i in 0..pop.len() {
        assert_eq!(ranks[i] == 0, recomputed[i] == 0);
    }
    assert!(pop.crowding().iter().all(|c| !c.is_nan()));
}

/// The acceptance check: median HV over 10 seeds within 0.5 % of pymoo's median (30
/// seeds) at pop 100 and 250 generations. Slow in debug builds; run with
/// `cargo test -p ftfof-moo --release -- --ignored`.
#[test]
#[ignore]
fn hypervolume_medians_match_pymoo() {
    type Case = (&'static str, Box<dyn Problem>, Vec<f64>, f64);
    let cases: Vec<Case> = vec![
        ("ZDT1", Box::new(Zdt1::new(30)), vec![1.1, 1.1], 0.86967),
        (
            "ZDT2",
            Box::new(ftfof_moo::problems::Zdt2::new(30)),
            vec![1.1, 1.1],
            0.53629,
        ),
        (
            "ZDT3",
            Box::new(ftfof_moo::problems::Zdt3::new(30)),
            vec![0.9370161519, 1.177336901],
            1.09484,
        ),
        (
            "DTLZ2",
            Box::new(Dtlz2::new(10, 3)),
            vec![1.1, 1.1, 1.1],
            0.70355,
        ),
        ("BNH", Box::new(Bnh), vec![149.6, 54.6], 6380.05),
        (
            "SRN",
            Box::new(Srn),
            vec![231.2115776, -5.958038396],
            24941.4,
        ),
    ];
    for (name, problem, reference, pymoo) in cases {
        let median = median_hv(problem.as_ref(), &reference, 0..10);
        let rel = (median - pymoo).abs() / pymoo;
        assert!(
            rel < 0.005,
            "{name}: median HV {median} vs pymoo {pymoo} ({rel:.4})"
        );
    }
}

fn median_hv(problem: &dyn Problem, reference: &[f64], seeds: std::ops::Range<u64>) -> f64 {
    let mut hvs: Vec<f64> = seeds
        .map(|s| {
            let r = minimize(
                problem,
                &Nsga2::new(),
                Termination::NGen(250),
                s,
                NoCallback,
            )
            .unwrap();
            hypervolume(&r.f, reference).unwrap()
        })
        .collect();
    hvs.sort_by(f64::total_cmp);
    let n = hvs.len();
    if n % 2 == 1 {
        hvs[n / 2]
    } else {
        0.5 * (hvs[n / 2 - 1] + hvs[n / 2])
    }
}

/// Quick subset of the acceptance check for the default (debug) test run: 3 seeds on ZDT1 and
/// BNH against pymoo's medians.
#[test]
fn hypervolume_quick_subset_matches_pymoo() {
    let z = median_hv(&Zdt1::new(30), &[1.1, 1.1], 0..3);
    assert!((z - 0.86967).abs() / 0.86967 < 0.005, "ZDT1 {z}");
    let b = median_hv(&Bnh, &[149.6, 54.6], 0..3);
    assert!((b - 6380.05).abs() / 6380.05 < 0.005, "BNH {b}");
}

/// ZDT1 evaluated on two threads inside the one batched call.
struct ParallelZdt1(Zdt1);
impl Problem for ParallelZdt1 {
    fn n_var(&self) -> usize {
        self.0.n_var()
    }
    fn n_obj(&self) -> usize {
        2
    }
    fn xl(&self) -> Vec<f64> {
        self.0.xl()
    }
    fn xu(&self) -> Vec<f64> {
        self.0.xu()
    }
    fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
        let n = x.rows();
        let half = n / 2;
        let rows = |r: std::ops::Range<usize>| x.select_rows(&r.collect::<Vec<_>>());
        let (a, b) = (rows(0..half), rows(half..n));
        let (fa, fb) = std::thread::scope(|s| {
            let ha = s.spawn(|| {
                let mut o = Evaluation::for_problem(&self.0, a.rows());
                self.0.evaluate(&a, &mut o).map(|_| o.f)
            });
            let hb = s.spawn(|| {
                let mut o = Evaluation::for_problem(&self.0, b.rows());
                self.0.evaluate(&b, &mut o).map(|_| o.f)
            });
            (ha.join().unwrap(), hb.join().unwrap())
        });
        let mut f = fa?;
        f.append_rows(&fb?)?;
        out.f = f;
        Ok(())
    }
}

#[test]
fn sync_problem_evaluated_in_parallel_gives_the_serial_result() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<Nsga2>();
    assert_send_sync::<Nsga2State>();
    assert_send_sync::<ParallelZdt1>();
    let alg = Nsga2::new().with_pop_size(40);
    let serial = minimize(&Zdt1::new(8), &alg, Termination::NGen(15), 6, NoCallback).unwrap();
    let parallel = minimize(
        &ParallelZdt1(Zdt1::new(8)),
        &alg,
        Termination::NGen(15),
        6,
        NoCallback,
    )
    .unwrap();
    assert_eq!(json(&serial), json(&parallel));
}

#[test]
fn exhausted_mating_stops_with_a_warning() {
    // Every variable is fixed (xl == xu): all offspring duplicate the single individual.
    struct Fixed;
    impl Problem for Fixed {
        fn n_var(&self) -> usize {
            2
        }
        fn n_obj(&self) -> usize {
            2
        }
        fn xl(&self) -> Vec<f64> {
            vec![0.5, 0.25]
        }
        fn xu(&self) -> Vec<f64> {
            vec![0.5, 0.25]
        }
        fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
            for i in 0..x.rows() {
                out.f.set(i, 0, x.get(i, 0));
                out.f.set(i, 1, x.get(i, 1));
            }
            Ok(())
        }
    }
    let alg = Nsga2::new().with_pop_size(10);
    let res = minimize(&Fixed, &alg, Termination::NGen(5), 0, NoCallback).unwrap();
    assert_eq!((res.n_gen, res.n_evals, res.pop.len()), (1, 1, 1));
    assert_eq!(res.warnings, vec![Warning::NoOffspring { n_gen: 2 }]);
    assert_eq!(res.x.row(0), &[0.5, 0.25]);
}

#[test]
fn corrupt_checkpoints_are_rejected() {
    let p = Zdt1::new(4);
    let alg = Nsga2::new().with_pop_size(10);
    let state = alg.initialize(&p, 1).unwrap();
    let text = json(&state);
    // A matrix whose data does not fit its shape fails to deserialise.
    let broken = text.replacen("\"rows\":10", "\"rows\":11", 1);
    assert_ne!(broken, text);
    let err = serde_json::from_str::<Nsga2State>(&broken).unwrap_err();
    assert!(err.to_string().contains("matrix data"), "{err}");
    // A population whose parts disagree is refused by `run`.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["pop"]["cv"].as_array_mut().unwrap().pop();
    let mut bad: Nsga2State = serde_json::from_value(v).unwrap();
    let err = alg
        .run(&p, &mut bad, Termination::NGen(3), NoCallback)
        .unwrap_err();
    assert!(
        err.to_string().contains("checkpoint population CV"),
        "{err}"
    );
    // Resuming with a different problem is refused.
    let mut ok: Nsga2State = serde_json::from_str(&text).unwrap();
    let err = alg
        .run(&Zdt1::new(5), &mut ok, Termination::NGen(3), NoCallback)
        .unwrap_err();
    assert!(matches!(err, MooError::StateMismatch(_)), "{err}");
}
