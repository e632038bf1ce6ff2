//! Criterion benchmarks: NSGA-II overhead per generation (pop 200, 12 variables, 5 objectives,
//! DTLZ2 as a trivially cheap problem, as in nsga2-pymoo.md §3) and the redundancy hierarchical
//! strategy on a 200-row front.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use ftfof_moo::problems::Dtlz2;
use ftfof_moo::rhs::redundancy_hierarchical_strategy;
use ftfof_moo::{Evaluation, Matrix, NoCallback, Nsga2, Problem, Termination};

fn nsga2_generation(c: &mut Criterion) {
    let problem = Dtlz2::new(12, 5);
    let alg = Nsga2::new().with_pop_size(200);
    let mut state = alg.initialize(&problem, 1).unwrap();
    // Warm up into a converged regime, like most of a 2000-generation run.
    alg.run(&problem, &mut state, Termination::NGen(100), NoCallback)
        .unwrap();
    let start = state.clone();
    c.bench_function("nsga2_generation_pop200_var12_obj5", |b| {
        b.iter_batched_ref(
            || start.clone(),
            |s| black_box(alg.step(&problem, s).unwrap()),
            criterion::BatchSize::SmallInput,
        )
    });
    // The evaluation share of a generation: 200 DTLZ2 rows.
    let x = state.pop().x().clone();
    c.bench_function("dtlz2_evaluate_200_rows", |b| {
        b.iter(|| {
            let mut out = Evaluation::for_problem(&problem, x.rows());
            problem.evaluate(black_box(&x), &mut out).unwrap();
            black_box(out)
        })
    });
}

fn rhs_200(c: &mut Criterion) {
    // A 200-row, 5-objective non-dominated front from NSGA-II on DTLZ2.
    let problem = Dtlz2::new(12, 5);
    let res = ftfof_moo::minimize(
        &problem,
        &Nsga2::new().with_pop_size(200),
        Termination::NGen(60),
        3,
        NoCallback,
    )
    .unwrap();
    let front: Matrix = res.pop.f().clone();
    assert_eq!(front.rows(), 200);
    c.bench_function("rhs_200_rows_5_objectives", |b| {
        b.iter(|| redundancy_hierarchical_strategy(black_box(&front), 0.9, 0.9).unwrap())
    });
}

criterion_group!(benches, nsga2_generation, rhs_200);
criterion_main!(benches);
