//! DILATE against the reference vectors (dilate.md §5.1) and the §3.4 property tests.

use ftfof_model::dilate::{
    DilateConfig, DilateWorkspace, GradientForm, dilate_loss, dtw, mse_loss, soft_dtw_and_tdi,
};
use serde_json::Value;

fn cases() -> Vec<Value> {
    let text = include_str!("fixtures/dilate_ref_cases.json");
    let v: Value = serde_json::from_str(text).unwrap();
    v["cases"].as_array().unwrap().clone()
}

fn flat(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .flat_map(|row| row.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
        .collect()
}

fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, f64::max)
}

fn eval(
    pred: &[f64],
    target: &[f64],
    b: usize,
    n: usize,
    cfg: DilateConfig,
    form: GradientForm,
    threads: usize,
) -> (ftfof_model::dilate::DilateValue, Vec<f64>) {
    let mut g = vec![0.0; b * n];
    let mut ws: Vec<_> = (0..threads).map(|_| DilateWorkspace::new(n)).collect();
    let v = dilate_loss(pred, target, b, n, cfg, Some((&mut g, form)), &mut ws).unwrap();
    (v, g)
}

#[test]
fn matches_reference_vectors() {
    let cases = cases();
    assert_eq!(cases.len(), 2);
    for c in &cases {
        let name = c["name"].as_str().unwrap();
        let b = c["B"].as_u64().unwrap() as usize;
        let n = c["N"].as_u64().unwrap() as usize;
        let cfg = DilateConfig {
            alpha: c["alpha"].as_f64().unwrap(),
            gamma: c["gamma"].as_f64().unwrap(),
        };
        let pred = flat(&c["pred"]);
        let target = flat(&c["target"]);
        let r64 = &c["ref64"];
        let (v, g_true) = eval(&pred, &target, b, n, cfg, GradientForm::True, 1);
        for (got, key) in [
            (v.loss, "loss"),
            (v.shape, "shape"),
            (v.temporal, "temporal"),
        ] {
            let want = r64[key].as_f64().unwrap();
            assert!((got - want).abs() < 1e-12, "{name} {key}: {got} vs {want}");
        }
        // Reference form: B × the true gradient, against the reference's autograd.
        let (_, g_ref) = eval(&pred, &target, b, n, cfg, GradientForm::Reference, 1);
        let want_ref = flat(&r64["grad_pred"]);
        let rel = max_rel(&g_ref, &want_ref);
        assert!(rel < 1e-10, "{name} reference grad rel err {rel}");
        for (gt, gr) in g_true.iter().zip(&g_ref) {
            assert!((gt * b as f64 - gr).abs() <= 1e-14 * gr.abs().max(1e-300) + 1e-300);
        }
        // True gradient against the spec64 implementation and the finite differences.
        let spec = flat(&c["spec64"]["grad_pred_true"]);
        let rel = max_rel(&g_true, &spec);
        assert!(rel < 1e-10, "{name} true grad vs spec64 rel err {rel}");
        let fd = flat(&c["fd64"]["grad_pred"]);
        let rel = max_rel(&g_true, &fd);
        assert!(rel < 1e-6, "{name} true grad vs fd64 rel err {rel}");
        let sl = c["spec64"]["loss"].as_f64().unwrap();
        assert!((v.loss - sl).abs() < 1e-12);
        // float32 reference: only ~1e-6 agreement is expected.
        let r32 = flat(&c["ref32"]["grad_pred"]);
        assert!(max_rel(&g_ref, &r32) < 1e-5);
        // Threads do not change a single bit.
        let (v2, g2) = eval(&pred, &target, b, n, cfg, GradientForm::True, 3);
        assert_eq!(v, v2);
        assert_eq!(g_true, g2);
    }
}

/// Deterministic pseudo-random numbers for the property tests (SplitMix64).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn vec(&mut self, n: usize) -> Vec<f64> {
        (0..n).map(|_| self.next()).collect()
    }
}

fn loss_only(pred: &[f64], target: &[f64], b: usize, n: usize, cfg: DilateConfig) -> f64 {
    let mut ws = [DilateWorkspace::new(n)];
    dilate_loss(pred, target, b, n, cfg, None, &mut ws)
        .unwrap()
        .loss
}

#[test]
fn finite_difference_gradient() {
    let mut rng = Lcg(7);
    for (b, n, alpha, gamma) in [(2, 9, 0.5, 0.1), (1, 15, 0.3, 0.5), (3, 6, 0.8, 1.0)] {
        let cfg = DilateConfig { alpha, gamma };
        let target = rng.vec(b * n);
        let pred: Vec<f64> = target
            .iter()
            .map(|t| t + 0.3 * (rng.next() - 0.5))
            .collect();
        let (_, g) = eval(&pred, &target, b, n, cfg, GradientForm::True, 1);
        let h = 1e-6;
        let mut fd = vec![0.0; b * n];
        for k in 0..b * n {
            let mut p = pred.clone();
            p[k] += h;
            let up = loss_only(&p, &target, b, n, cfg);
            p[k] -= 2.0 * h;
            let down = loss_only(&p, &target, b, n, cfg);
            fd[k] = (up - down) / (2.0 * h);
        }
        let rel = max_rel(&g, &fd);
        assert!(rel < 1e-6, "B{b} N{n}: rel err {rel}");
    }
}

#[test]
fn alignment_properties_and_symmetry() {
    let mut rng = Lcg(11);
    let n = 12;
    let a = rng.vec(n);
    let b = rng.vec(n);
    let mut ws = DilateWorkspace::new(n);
    let (s_ab, t_ab) = soft_dtw_and_tdi(&a, &b, 0.05, &mut ws).unwrap();
    assert!((ws.alignment(n - 1, n - 1).unwrap() - 1.0).abs() < 1e-15);
    assert!((ws.alignment(0, 0).unwrap() - 1.0).abs() < 1e-12);
    for i in 0..n {
        let mut row_max: f64 = 0.0;
        for j in 0..n {
            let e = ws.alignment(i, j).unwrap();
            assert!((-1e-15..=1.0 + 1e-12).contains(&e), "E[{i},{j}] = {e}");
            row_max = row_max.max(e);
        }
        assert!(row_max > 0.0);
    }
    assert_eq!(ws.alignment(n, 0), None);
    let (s_ba, t_ba) = soft_dtw_and_tdi(&b, &a, 0.05, &mut ws).unwrap();
    assert!((s_ab - s_ba).abs() < 1e-12 * s_ab.abs().max(1.0));
    assert!((t_ab - t_ba).abs() < 1e-12);
    // The full loss is symmetric too.
    let cfg = DilateConfig::default();
    let l1 = loss_only(&a, &b, 1, n, cfg);
    let l2 = loss_only(&b, &a, 1, n, cfg);
    assert!((l1 - l2).abs() < 1e-12);
}

#[test]
fn soft_dtw_tends_to_hard_dtw() {
    let mut rng = Lcg(3);
    let n = 10;
    let a = rng.vec(n);
    let b = rng.vec(n);
    let hard = dtw(&a, &b).unwrap();
    let mut ws = DilateWorkspace::new(n);
    let mut prev_gap = f64::INFINITY;
    for gamma in [1e-1, 1e-2, 1e-3, 1e-4] {
        let (s, _) = soft_dtw_and_tdi(&a, &b, gamma, &mut ws).unwrap();
        // soft-min ≥ min − γ ln 3 per cell, so sdtw ∈ [dtw − γ·(2n−1)·ln 3, dtw].
        assert!(s <= hard + 1e-12, "γ={gamma}: {s} > {hard}");
        let gap = hard - s;
        assert!(gap <= gamma * (2 * n - 1) as f64 * 3f64.ln() + 1e-12);
        assert!(gap <= prev_gap + 1e-15);
        prev_gap = gap;
    }
    assert!(prev_gap < 1e-3);
    // Plain DP check of `dtw` on a tiny hand case: a = [0, 1], b = [0, 0, 1] padded to equal n.
    assert_eq!(dtw(&[0.0, 1.0, 1.0], &[0.0, 0.0, 1.0]).unwrap(), 0.0);
    assert_eq!(
        dtw(&[0.0, 0.0], &[1.0, 2.0]).unwrap(),
        1.0 + 4.0 + 0.0f64.max(0.0)
    );
}

/// E is ∂sdtw/∂Δ; the temporal gradient goes through the HVP. Check the HVP along Z = Ω by a
/// finite difference of tdi = ⟨E, Ω⟩ in the prediction (α = 0 isolates the temporal term), and
/// check α = 1 equals the pure soft-DTW gradient by finite differences of the sdtw value.
#[test]
fn alpha_limits_and_hvp() {
    let mut rng = Lcg(5);
    let n = 8;
    let target = rng.vec(n);
    let pred: Vec<f64> = target
        .iter()
        .map(|t| t + 0.2 * (rng.next() - 0.5))
        .collect();
    let gamma = 0.2;
    let mut ws = DilateWorkspace::new(n);
    let (sdtw, tdi) = soft_dtw_and_tdi(&pred, &target, gamma, &mut ws).unwrap();
    for (alpha, want) in [(1.0, sdtw), (0.0, tdi)] {
        let cfg = DilateConfig { alpha, gamma };
        let (v, g) = eval(&pred, &target, 1, n, cfg, GradientForm::True, 1);
        assert!((v.loss - want).abs() < 1e-14);
        let h = 1e-6;
        for k in 0..n {
            let mut p = pred.clone();
            p[k] += h;
            let (s1, t1) = soft_dtw_and_tdi(&p, &target, gamma, &mut ws).unwrap();
            p[k] -= 2.0 * h;
            let (s2, t2) = soft_dtw_and_tdi(&p, &target, gamma, &mut ws).unwrap();
            let fd = if alpha == 1.0 {
                (s1 - s2) / (2.0 * h)
            } else {
                (t1 - t2) / (2.0 * h)
            };
            assert!(
                (g[k] - fd).abs() < 1e-6 * fd.abs().max(1e-2),
                "α={alpha} k={k}: {} vs {fd}",
                g[k]
            );
        }
    }
}

#[test]
fn mse_value_and_gradient() {
    let p = [1.0, 2.0, 3.0, 4.0];
    let t = [1.5, 2.0, 2.0, 4.0];
    let mut g = [0.0; 4];
    let l = mse_loss(&p, &t, 2, 2, Some(&mut g)).unwrap();
    assert!((l - (0.25 + 1.0) / 4.0).abs() < 1e-15);
    assert_eq!(g, [-0.25, 0.0, 0.5, 0.0]);
}

#[test]
fn bad_inputs_are_errors() {
    let mut ws = [DilateWorkspace::new(3)];
    let cfg = DilateConfig::default();
    let e = dilate_loss(&[0.0; 5], &[0.0; 6], 2, 3, cfg, None, &mut ws).unwrap_err();
    assert!(e.to_string().contains("prediction"), "{e}");
    let mut p = [0.0; 6];
    p[4] = f64::NAN;
    let e = dilate_loss(&p, &[0.0; 6], 2, 3, cfg, None, &mut ws)
        .unwrap_err()
        .to_string();
    assert!(e.contains("row 1") && e.contains("index 1"), "{e}");
    let bad = DilateConfig {
        alpha: 1.5,
        gamma: 0.01,
    };
    assert!(dilate_loss(&[0.0; 6], &[0.0; 6], 2, 3, bad, None, &mut ws).is_err());
    let bad = DilateConfig {
        alpha: 0.5,
        gamma: 0.0,
    };
    assert!(dilate_loss(&[0.0; 6], &[0.0; 6], 2, 3, bad, None, &mut ws).is_err());
    assert!(dilate_loss(&[0.0; 6], &[0.0; 6], 2, 3, cfg, None, &mut []).is_err());
    let mut g = [0.0; 5];
    assert!(
        dilate_loss(
            &[0.0; 6],
            &[0.0; 6],
            2,
            3,
            cfg,
            Some((&mut g, GradientForm::True)),
            &mut ws
        )
        .is_err()
    );
}
