//! Adam against a hand-computed three-step sequence, gradient clipping, and a finite-difference
//! check of the whole BPTT on a tiny GRU.

use ftfof_model::adam::{Adam, AdamConfig, clip_grad_norm};
use ftfof_model::{Gru, GruTape};

/// Expected (m, v, p) after each step, computed by hand from torch.optim.Adam's update rule in
/// f64: p0 = 0.5, gradients 0.1, −0.2, 0.05, defaults (lr 1e-3, β 0.9/0.999, eps 1e-8).
const DEFAULTS: [(f64, f64, f64); 3] = [
    (0.01, 1.0e-5, 0.4990000001),
    (-0.011, 4.999e-5, 0.4993661036038849),
    (-0.0049, 5.244001e-5, 0.49950279425660216),
];

/// Same with p0 = −1.5, gradients 2, 0.5, −1, lr 0.01, weight decay 0.1 (L2 form).
const WITH_DECAY: [(f64, f64, f64); 3] = [
    (0.185, 0.0034225, -1.509999999945946),
    (
        0.2014000000005405,
        0.0035408785000037766,
        -1.517964467486797,
    ),
    (
        0.06608035532561851,
        0.004863972676246658,
        -1.5198785072507257,
    ),
];

fn check(config: AdamConfig, p0: f32, grads: [f32; 3], want: &[(f64, f64, f64); 3]) {
    let mut adam = Adam::new(config, 1).unwrap();
    let mut p = [p0];
    for (k, (g, (m, v, pw))) in grads.iter().zip(want).enumerate() {
        adam.step_slice(&mut p, &[*g]).unwrap();
        assert_eq!(adam.step, k as u64 + 1);
        let rel = |a: f32, b: f64| (f64::from(a) - b).abs() / b.abs();
        assert!(
            rel(adam.m[0], *m) < 1e-6,
            "step {k}: m {} vs {m}",
            adam.m[0]
        );
        assert!(
            rel(adam.v[0], *v) < 1e-6,
            "step {k}: v {} vs {v}",
            adam.v[0]
        );
        assert!(
            (f64::from(p[0]) - pw).abs() < 2e-7,
            "step {k}: p {} vs {pw}",
            p[0]
        );
    }
}

#[test]
fn adam_three_steps() {
    check(AdamConfig::default(), 0.5, [0.1, -0.2, 0.05], &DEFAULTS);
    let cfg = AdamConfig {
        lr: 0.01,
        weight_decay: 0.1,
        ..AdamConfig::default()
    };
    check(cfg, -1.5, [2.0, 0.5, -1.0], &WITH_DECAY);
}

#[test]
fn adam_rejects_bad_config_and_lengths() {
    let bad = AdamConfig {
        beta2: 1.0,
        ..AdamConfig::default()
    };
    assert!(Adam::new(bad, 3).is_err());
    let bad = AdamConfig {
        lr: f64::NAN,
        ..AdamConfig::default()
    };
    assert!(Adam::new(bad, 3).is_err());
    let mut a = Adam::new(AdamConfig::default(), 3).unwrap();
    assert!(a.step_slice(&mut [0.0; 2], &[0.0; 3]).is_err());
    let mut g = Gru::zeros(2, 3).unwrap();
    let grads = Gru::zeros(2, 4).unwrap();
    assert!(a.step_gru(&mut g, &grads).is_err());
}

#[test]
fn clipping_follows_torch() {
    let mut g = Gru::zeros(1, 1).unwrap();
    // 6 parameters: w_ih 3, w_hh 3, b_ih 3, b_hh 3, head_w 1, head_b 1 = 14; set two of them.
    g.tensors_mut()[4][0] = 3.0;
    g.tensors_mut()[5][0] = 4.0;
    let norm = clip_grad_norm(&mut g, 1.0).unwrap();
    assert!((norm - 5.0).abs() < 1e-12);
    let c = 1.0 / (5.0 + 1e-6);
    assert!((f64::from(g.tensors()[4][0]) - 3.0 * c).abs() < 1e-7);
    assert!((f64::from(g.tensors()[5][0]) - 4.0 * c).abs() < 1e-7);
    // Below the threshold nothing changes.
    let before = g.clone();
    clip_grad_norm(&mut g, 10.0).unwrap();
    assert_eq!(g, before);
    assert!(clip_grad_norm(&mut g, 0.0).is_err());
}

/// An independent, plain f64 GRU + read-out written from PyTorch's equations (tensors given in
/// PyTorch layout), returning Σ c_k y_k.
fn loss64(
    p: &[Vec<f64>; 6],
    input: usize,
    hidden: usize,
    x: &[f64],
    b: usize,
    t: usize,
    c: &[f64],
) -> f64 {
    let (wih, whh, bih, bhh, hw, hb) = (&p[0], &p[1], &p[2], &p[3], &p[4], p[5][0]);
    let sig = |v: f64| 1.0 / (1.0 + (-v).exp());
    let mut total = 0.0;
    for bi in 0..b {
        let mut h = vec![0.0; hidden];
        for ti in 0..t {
            let xt = &x[(bi * t + ti) * input..][..input];
            let gi = |row: usize| {
                bih[row]
                    + (0..input)
                        .map(|k| wih[row * input + k] * xt[k])
                        .sum::<f64>()
            };
            let gh = |row: usize, h: &[f64]| {
                bhh[row]
                    + (0..hidden)
                        .map(|k| whh[row * hidden + k] * h[k])
                        .sum::<f64>()
            };
            let mut hn = vec![0.0; hidden];
            for j in 0..hidden {
                let r = sig(gi(j) + gh(j, &h));
                let z = sig(gi(hidden + j) + gh(hidden + j, &h));
                let n = (gi(2 * hidden + j) + r * gh(2 * hidden + j, &h)).tanh();
                hn[j] = (1.0 - z) * n + z * h[j];
            }
            h = hn;
            let y = hb + (0..hidden).map(|j| hw[j] * h[j]).sum::<f64>();
            total += c[bi * t + ti] * y;
        }
    }
    total
}

#[test]
fn bptt_matches_finite_differences() {
    let (input, hidden, b, t) = (3, 4, 2, 6);
    let mut model = Gru::init(input, hidden, 42).unwrap();
    // Scale the weights up so that the gates are far from linear.
    for tsr in model.tensors_mut() {
        for v in tsr.iter_mut() {
            *v *= 2.0;
        }
    }
    let x: Vec<f32> = (0..b * t * input)
        .map(|k| ((k as f32) * 0.731).sin())
        .collect();
    let c: Vec<f32> = (0..b * t).map(|k| ((k as f32) * 1.37).cos()).collect();
    let mut tape = GruTape::new();
    let mut y = vec![0.0; b * t];
    model.forward_train(&x, b, t, &mut y, &mut tape).unwrap();
    let mut grads = Gru::zeros(input, hidden).unwrap();
    model.backward(&x, &c, &mut tape, &mut grads).unwrap();

    let p64: [Vec<f64>; 6] = model
        .tensors()
        .map(|t| t.iter().map(|&v| f64::from(v)).collect());
    let x64: Vec<f64> = x.iter().map(|&v| f64::from(v)).collect();
    let c64: Vec<f64> = c.iter().map(|&v| f64::from(v)).collect();
    // The f32 forward agrees with the independent f64 one.
    let l32: f64 = y.iter().zip(&c64).map(|(y, c)| f64::from(*y) * c).sum();
    let l64 = loss64(&p64, input, hidden, &x64, b, t, &c64);
    assert!((l32 - l64).abs() < 1e-5, "{l32} vs {l64}");
    let h = 1e-6;
    let mut worst = 0.0f64;
    for ti in 0..6 {
        for k in 0..p64[ti].len() {
            let mut pp = p64.clone();
            pp[ti][k] += h;
            let up = loss64(&pp, input, hidden, &x64, b, t, &c64);
            pp[ti][k] -= 2.0 * h;
            let down = loss64(&pp, input, hidden, &x64, b, t, &c64);
            let fd = (up - down) / (2.0 * h);
            let an = f64::from(grads.tensors()[ti][k]);
            let err = (an - fd).abs() / fd.abs().max(1e-2);
            worst = worst.max(err);
            assert!(
                err < 1e-5,
                "tensor {ti} index {k}: analytic {an} vs fd {fd}"
            );
        }
    }
    eprintln!("BPTT vs f64 finite differences: worst relative error {worst:e}");
}
