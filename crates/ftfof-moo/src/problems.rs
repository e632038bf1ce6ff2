//! Standard test problems, defined exactly as in pymoo 0.6.2, with their analytic Pareto
//! fronts: ZDT1, ZDT2, ZDT3, DTLZ2, and the constrained BNH and SRN.

use std::f64::consts::PI;

use crate::matrix::Matrix;
use crate::problem::{EvalError, Evaluation, Problem};

/// `n` evenly spaced values from `a` to `b` inclusive (numpy's `linspace`).
fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![a],
        _ => (0..n)
            .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
            .collect(),
    }
}

fn front_from(points: impl Iterator<Item = [f64; 2]>) -> Matrix {
    let data: Vec<f64> = points.flat_map(|p| p.into_iter()).collect();
    Matrix::new(data.len() / 2, 2, data).expect("two columns")
}

/// ZDT's `g = 1 + 9/(n − 1)·Σ_{i≥2} x_i`.
fn zdt_g(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 2 {
        return 1.0;
    }
    1.0 + 9.0 / (n - 1) as f64 * x[1..].iter().sum::<f64>()
}

macro_rules! zdt {
    ($name:ident, $doc:literal, $f2:expr) => {
        #[doc = $doc]
        #[derive(Clone, Debug)]
        pub struct $name {
            n_var: usize,
        }

        impl $name {
            /// The problem with `n_var` variables in `[0, 1]` (pymoo's default is 30).
            pub fn new(n_var: usize) -> Self {
                Self { n_var }
            }
        }

        impl Default for $name {
            fn default() -> Self {
                Self::new(30)
            }
        }

        impl Problem for $name {
            fn n_var(&self) -> usize {
                self.n_var
            }
            fn n_obj(&self) -> usize {
                2
            }
            fn xl(&self) -> Vec<f64> {
                vec![0.0; self.n_var]
            }
            fn xu(&self) -> Vec<f64> {
                vec![1.0; self.n_var]
            }
            fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
                let f2: fn(f64, f64) -> f64 = $f2;
                for i in 0..x.rows() {
                    let r = x.row(i);
                    let f1 = r[0];
                    let g = zdt_g(r);
                    out.f.set(i, 0, f1);
                    out.f.set(i, 1, g * f2(f1, g));
                }
                Ok(())
            }
        }
    };
}

zdt!(
    Zdt1,
    "ZDT1: `f1 = x1`, `f2 = g(1 − sqrt(f1/g))`; convex front `f2 = 1 − sqrt(f1)`.",
    |f1, g| 1.0 - (f1 / g).sqrt()
);
zdt!(
    Zdt2,
    "ZDT2: `f1 = x1`, `f2 = g(1 − (f1/g)²)`; concave front `f2 = 1 − f1²`.",
    |f1, g| 1.0 - (f1 / g).powi(2)
);
zdt!(
    Zdt3,
    "ZDT3: `f1 = x1`, `f2 = g(1 − sqrt(f1/g) − (f1/g)·sin(10π f1))`; disconnected front.",
    |f1, g| 1.0 - (f1 / g).sqrt() - (f1 / g) * (10.0 * PI * f1).sin()
);

impl Zdt1 {
    /// `n_points` points of the analytic front, `f1` evenly spaced in `[0, 1]`.
    pub fn pareto_front(&self, n_points: usize) -> Matrix {
        front_from(
            linspace(0.0, 1.0, n_points)
                .into_iter()
                .map(|f1| [f1, 1.0 - f1.sqrt()]),
        )
    }
}

impl Zdt2 {
    /// `n_points` points of the analytic front, `f1` evenly spaced in `[0, 1]`.
    pub fn pareto_front(&self, n_points: usize) -> Matrix {
        front_from(
            linspace(0.0, 1.0, n_points)
                .into_iter()
                .map(|f1| [f1, 1.0 - f1 * f1]),
        )
    }
}

/// The `f1` intervals of ZDT3's disconnected front (pymoo's `_calc_pareto_front`).
pub const ZDT3_REGIONS: [[f64; 2]; 5] = [
    [0.0, 0.0830015349],
    [0.182228780, 0.2577623634],
    [0.4093136748, 0.4538821041],
    [0.6183967944, 0.6525117038],
    [0.8233317983, 0.8518328654],
];

impl Zdt3 {
    /// About `n_points` points of the analytic front: `n_points / 5` per region of
    /// [`ZDT3_REGIONS`], `f2 = 1 − sqrt(f1) − f1·sin(10π f1)`.
    pub fn pareto_front(&self, n_points: usize) -> Matrix {
        let per = (n_points / ZDT3_REGIONS.len()).max(2);
        front_from(ZDT3_REGIONS.iter().flat_map(move |&[a, b]| {
            linspace(a, b, per)
                .into_iter()
                .map(|f1| [f1, 1.0 - f1.sqrt() - f1 * (10.0 * PI * f1).sin()])
        }))
    }
}

/// DTLZ2 with `n_obj` objectives and `n_var` variables in `[0, 1]` (pymoo's defaults: 3
/// objectives, 10 variables). `g = Σ_{last n_var − n_obj + 1} (x_i − 0.5)²`; the front is the
/// positive octant of the unit sphere.
#[derive(Clone, Debug)]
pub struct Dtlz2 {
    n_var: usize,
    n_obj: usize,
}

impl Dtlz2 {
    /// DTLZ2 with the given sizes; needs `n_var >= n_obj >= 2` to be meaningful.
    pub fn new(n_var: usize, n_obj: usize) -> Self {
        Self { n_var, n_obj }
    }

    /// The front as `das_dennis(n_partitions, n_obj)` directions scaled to unit length (as
    /// pymoo's `ref_dirs / norm`).
    pub fn pareto_front(&self, n_partitions: usize) -> Matrix {
        let mut d = das_dennis(n_partitions, self.n_obj);
        for i in 0..d.rows() {
            let row = d.row_mut(i);
            let norm = row.iter().map(|v| v * v).sum::<f64>().sqrt();
            row.iter_mut().for_each(|v| *v /= norm);
        }
        d
    }
}

impl Default for Dtlz2 {
    fn default() -> Self {
        Self::new(10, 3)
    }
}

impl Problem for Dtlz2 {
    fn n_var(&self) -> usize {
        self.n_var
    }
    fn n_obj(&self) -> usize {
        self.n_obj
    }
    fn xl(&self) -> Vec<f64> {
        vec![0.0; self.n_var]
    }
    fn xu(&self) -> Vec<f64> {
        vec![1.0; self.n_var]
    }
    fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
        let m = self.n_obj;
        if m < 1 || self.n_var < m {
            return Err(
                format!("DTLZ2 needs n_var >= n_obj >= 1, got {} < {m}", self.n_var).into(),
            );
        }
        for i in 0..x.rows() {
            let r = x.row(i);
            let (pos, dist) = r.split_at(m - 1);
            let g: f64 = dist.iter().map(|v| (v - 0.5) * (v - 0.5)).sum();
            for k in 0..m {
                // f_k = (1 + g) Π_{j < m-1-k} cos(x_j π/2) · sin(x_{m-1-k} π/2) (k > 0)
                let upto = m - 1 - k;
                let mut v = 1.0 + g;
                for &p in &pos[..upto] {
                    v *= (p * PI / 2.0).cos();
                }
                if k > 0 {
                    v *= (pos[upto] * PI / 2.0).sin();
                }
                out.f.set(i, k, v);
            }
        }
        Ok(())
    }
}

/// Das–Dennis structured reference directions: every vector of `n_obj` non-negative multiples
/// of `1/n_partitions` summing to 1, in lexicographically descending order of the first
/// component.
pub fn das_dennis(n_partitions: usize, n_obj: usize) -> Matrix {
    fn rec(
        left: usize,
        depth: usize,
        n_obj: usize,
        cur: &mut Vec<usize>,
        out: &mut Vec<f64>,
        p: usize,
    ) {
        if depth == n_obj - 1 {
            cur.push(left);
            out.extend(cur.iter().map(|&c| c as f64 / p as f64));
            cur.pop();
            return;
        }
        for v in (0..=left).rev() {
            cur.push(v);
            rec(left - v, depth + 1, n_obj, cur, out, p);
            cur.pop();
        }
    }
    if n_obj == 0 || n_partitions == 0 {
        return Matrix::zeros(0, n_obj);
    }
    let mut data = Vec::new();
    rec(
        n_partitions,
        0,
        n_obj,
        &mut Vec::new(),
        &mut data,
        n_partitions,
    );
    Matrix::new(data.len() / n_obj, n_obj, data).expect("rows of n_obj")
}

/// BNH (Binh and Korn): 2 variables in `[0, 5] × [0, 3]`, `f1 = 4x1² + 4x2²`,
/// `f2 = (x1 − 5)² + (x2 − 5)²`, `g1 = ((x1 − 5)² + x2² − 25)/25 ≤ 0`,
/// `g2 = −((x1 − 8)² + (x2 + 3)² − 7.7)/7.7 ≤ 0`.
#[derive(Clone, Debug, Default)]
pub struct Bnh;

impl Bnh {
    /// pymoo's front: `x1` evenly spaced in `[0, 5]`, `x2 = min(x1, 3)` (x2 = 3 where x1 ≥ 3).
    pub fn pareto_front(&self, n_points: usize) -> Matrix {
        front_from(linspace(0.0, 5.0, n_points).into_iter().map(|x1| {
            let x2 = if x1 >= 3.0 { 3.0 } else { x1 };
            bnh_f(x1, x2)
        }))
    }
}

fn bnh_f(x1: f64, x2: f64) -> [f64; 2] {
    [
        4.0 * x1 * x1 + 4.0 * x2 * x2,
        (x1 - 5.0).powi(2) + (x2 - 5.0).powi(2),
    ]
}

impl Problem for Bnh {
    fn n_var(&self) -> usize {
        2
    }
    fn n_obj(&self) -> usize {
        2
    }
    fn n_ieq_constr(&self) -> usize {
        2
    }
    fn xl(&self) -> Vec<f64> {
        vec![0.0, 0.0]
    }
    fn xu(&self) -> Vec<f64> {
        vec![5.0, 3.0]
    }
    fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
        for i in 0..x.rows() {
            let (x1, x2) = (x.get(i, 0), x.get(i, 1));
            let f = bnh_f(x1, x2);
            out.f.set(i, 0, f[0]);
            out.f.set(i, 1, f[1]);
            out.g
                .set(i, 0, (1.0 / 25.0) * ((x1 - 5.0).powi(2) + x2 * x2 - 25.0));
            out.g.set(
                i,
                1,
                -1.0 / 7.7 * ((x1 - 8.0).powi(2) + (x2 + 3.0).powi(2) - 7.7),
            );
        }
        Ok(())
    }
}

/// SRN (Srinivas and Deb): 2 variables in `[−20, 20]²`, `f1 = 2 + (x1 − 2)² + (x2 − 1)²`,
/// `f2 = 9x1 − (x2 − 1)²`, `g1 = x1² + x2² − 225 ≤ 0`, `g2 = x1 − 3x2 + 10 ≤ 0`.
#[derive(Clone, Debug, Default)]
pub struct Srn;

fn srn_f(x1: f64, x2: f64) -> [f64; 2] {
    [
        2.0 + (x1 - 2.0).powi(2) + (x2 - 1.0).powi(2),
        9.0 * x1 - (x2 - 1.0).powi(2),
    ]
}

impl Srn {
    /// pymoo's front: `x1 = −2.5`, `x2` evenly spaced in `[2.5, 14.7902]`.
    pub fn pareto_front(&self, n_points: usize) -> Matrix {
        front_from(
            linspace(2.5, 14.7902, n_points)
                .into_iter()
                .map(|x2| srn_f(-2.5, x2)),
        )
    }
}

impl Problem for Srn {
    fn n_var(&self) -> usize {
        2
    }
    fn n_obj(&self) -> usize {
        2
    }
    fn n_ieq_constr(&self) -> usize {
        2
    }
    fn xl(&self) -> Vec<f64> {
        vec![-20.0, -20.0]
    }
    fn xu(&self) -> Vec<f64> {
        vec![20.0, 20.0]
    }
    fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
        for i in 0..x.rows() {
            let (x1, x2) = (x.get(i, 0), x.get(i, 1));
            let f = srn_f(x1, x2);
            out.f.set(i, 0, f[0]);
            out.f.set(i, 1, f[1]);
            out.g.set(i, 0, x1 * x1 + x2 * x2 - 225.0);
            out.g.set(i, 1, x1 - 3.0 * x2 + 10.0);
        }
        Ok(())
    }
}
