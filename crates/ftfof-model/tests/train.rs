//! Training library: learning on a synthetic task (DILATE and MSE), determinism, resume, NaN guard,
//! model files with sidecars, and the surrogate's folded normalisation.

use ftfof_model::dilate::{DilateConfig, DilateWorkspace, dilate_loss};
use ftfof_model::io::{ModelManifest, load_model, save_model, sidecar_path};
use ftfof_model::surrogate::{Surrogate, series_metrics};
use ftfof_model::train::{
    Checkpoint, Control, Dataset, EpochRecord, LossKind, NanPolicy, Normalisation, StopReason,
    TrainConfig, TrainObserver, Trainer, split_indices,
};
use ftfof_model::{GruWorkspace, ModelError};

const N: usize = 60;
const T: usize = 20;
const F: usize = 2;

/// Inputs [sin θ_t, cos θ_t]·2 + 3 (un-normalised on purpose) with θ_t = ω t + φ, target
/// 5 + 2·sin(θ_t + 0.8): a known smooth function of the inputs.
fn synthetic(seed: u64) -> Dataset {
    let mut s = seed;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut x = Vec::with_capacity(N * T * F);
    let mut y = Vec::with_capacity(N * T);
    for _ in 0..N {
        let phi = next() * std::f64::consts::TAU;
        let omega = 0.15 + 0.3 * next();
        for t in 0..T {
            let th = omega * t as f64 + phi;
            x.push((3.0 + 2.0 * th.sin()) as f32);
            x.push((3.0 + 2.0 * th.cos()) as f32);
            y.push((5.0 + 2.0 * (th + 0.8).sin()) as f32);
        }
    }
    Dataset::new(x, y, N, T, F).unwrap()
}

fn config(loss: LossKind, epochs: usize) -> TrainConfig {
    TrainConfig {
        hidden_size: 8,
        loss,
        batch_size: 8,
        max_epochs: epochs,
        patience: 1000,
        seed: 7,
        adam: ftfof_model::adam::AdamConfig {
            lr: 1e-2,
            ..Default::default()
        },
        ..TrainConfig::default()
    }
}

/// DILATE loss of a perfect prediction on the validation split: the floor of the loss.
fn dilate_floor(t: &Trainer, data: &Dataset, cfg: DilateConfig) -> f64 {
    let (_, val) = t.split();
    let norm = t.normalisation();
    let mut y = Vec::new();
    for &r in val {
        y.extend(
            data.target(r)
                .unwrap()
                .iter()
                .map(|&v| f64::from((v - norm.output_mean) / norm.output_std)),
        );
    }
    let mut ws = [DilateWorkspace::new(T)];
    dilate_loss(&y, &y, val.len(), T, cfg, None, &mut ws)
        .unwrap()
        .loss
}

#[test]
fn learns_synthetic_task_with_mse_and_dilate() {
    let data = synthetic(1);
    // MSE: the validation loss (floor 0) must fall by a factor ≥ 100.
    let mut t = Trainer::new(&data, config(LossKind::Mse, 40)).unwrap();
    let initial = t.validation_loss().unwrap();
    assert_eq!(t.run(&mut ()).unwrap(), StopReason::MaxEpochs);
    let best = t.best_val_loss();
    eprintln!("MSE: initial val {initial:.4}, best val {best:.5}");
    assert!(best < initial / 100.0, "MSE {initial} → {best}");
    assert_eq!(t.records().len(), 40);

    // DILATE: the excess over the perfect-prediction floor must fall by a factor ≥ 20.
    let dcfg = DilateConfig {
        alpha: 0.5,
        gamma: 0.01,
    };
    let loss = LossKind::Dilate {
        alpha: dcfg.alpha,
        gamma: dcfg.gamma,
    };
    let mut t = Trainer::new(&data, config(loss, 40)).unwrap();
    let floor = dilate_floor(&t, &data, dcfg);
    let initial = t.validation_loss().unwrap();
    t.run(&mut ()).unwrap();
    let best = t.best_val_loss();
    eprintln!("DILATE: floor {floor:.4}, initial val {initial:.4}, best val {best:.4}");
    assert!(
        best - floor < (initial - floor) / 20.0,
        "DILATE {initial} → {best} (floor {floor})"
    );
}

#[test]
fn same_seed_is_bit_identical_and_threads_do_not_matter() {
    let data = synthetic(2);
    let loss = LossKind::default();
    let mut a = Trainer::new(&data, config(loss, 3)).unwrap();
    a.run(&mut ()).unwrap();
    let mut cfg = config(loss, 3);
    cfg.threads = 2;
    let mut b = Trainer::new(&data, cfg).unwrap();
    b.run(&mut ()).unwrap();
    assert_eq!(a.model(), b.model());
    assert_eq!(a.best_model(), b.best_model());
    let losses = |t: &Trainer| -> Vec<(u64, u64)> {
        t.records()
            .iter()
            .map(|r| (r.train_loss.to_bits(), r.val_loss.to_bits()))
            .collect()
    };
    assert_eq!(losses(&a), losses(&b));
    // A different seed gives different weights.
    let mut cfg = config(loss, 1);
    cfg.seed = 8;
    let mut c = Trainer::new(&data, cfg).unwrap();
    c.run(&mut ()).unwrap();
    assert_ne!(c.model(), a.model());
}

#[test]
fn resume_equals_uninterrupted_run() {
    let data = synthetic(3);
    let mut cfg = config(LossKind::default(), 6);
    cfg.clip_grad_norm = Some(0.5);
    let mut full = Trainer::new(&data, cfg.clone()).unwrap();
    full.run(&mut ()).unwrap();

    /// Stops after epoch 2, as if the process had been killed there.
    struct KillAfter(usize, Option<Vec<u8>>);
    impl TrainObserver for KillAfter {
        fn on_epoch(&mut self, r: &EpochRecord, t: &Trainer) -> Control {
            self.1 = Some(t.checkpoint().to_bytes().unwrap());
            if r.epoch == self.0 {
                Control::Stop
            } else {
                Control::Continue
            }
        }
    }
    let mut first = Trainer::new(&data, cfg).unwrap();
    let mut obs = KillAfter(2, None);
    assert_eq!(first.run(&mut obs).unwrap(), StopReason::Observer);
    drop(first);
    let ck = Checkpoint::from_bytes(&obs.1.unwrap()).unwrap();
    assert_eq!(ck.epoch, 2);
    // Through a file, as the CLI does.
    let dir = std::env::temp_dir().join(format!("ftfof-model-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.safetensors");
    ck.save(&path).unwrap();
    let ck = Checkpoint::load(&path).unwrap();
    let mut resumed = Trainer::resume(&data, ck).unwrap();
    resumed.run(&mut ()).unwrap();
    assert_eq!(resumed.model(), full.model());
    assert_eq!(resumed.best_model(), full.best_model());
    assert_eq!(
        resumed.best_val_loss().to_bits(),
        full.best_val_loss().to_bits()
    );
    let strip = |t: &Trainer| -> Vec<EpochRecord> {
        t.records()
            .iter()
            .cloned()
            .map(|mut r| {
                r.wall_time_s = 0.0;
                r
            })
            .collect()
    };
    assert_eq!(strip(&resumed), strip(&full));
    // loss.csv
    let csv = dir.join("loss.csv");
    ftfof_model::train::write_loss_csv(&csv, resumed.records()).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 7);
    assert_eq!(lines[0], EpochRecord::CSV_HEADER);
    assert!(lines[6].starts_with("6,"));
    assert_eq!(lines[3].split(',').count(), 7);
    // No wall time in the log or the checkpoint: the same run gives the same bytes.
    assert!(!lines[0].contains("wall_time"));
    let again = dir.join("loss-again.csv");
    ftfof_model::train::write_loss_csv(&again, full.records()).unwrap();
    assert_eq!(std::fs::read(&csv).unwrap(), std::fs::read(&again).unwrap());
    // Resuming on other data is refused.
    let other = synthetic(4);
    let ck = Checkpoint::load(&path).unwrap();
    assert!(matches!(
        Trainer::resume(&other, ck),
        Err(ModelError::Checkpoint(_))
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn nan_guard_stops_or_rolls_back() {
    let data = synthetic(5);
    // A learning rate of 1e38 drives the weights to overflow on the first steps.
    let mut cfg = config(LossKind::Mse, 10);
    cfg.adam.lr = 1e38;
    let mut t = Trainer::new(&data, cfg.clone()).unwrap();
    match t.run(&mut ()) {
        Err(ModelError::Diverged { epoch, .. }) => assert_eq!(epoch, 1),
        other => panic!("expected divergence, got {other:?}"),
    }
    let e = Trainer::new(&data, cfg.clone())
        .unwrap()
        .run(&mut ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("epoch 1"), "{e}");

    cfg.nan_policy = NanPolicy::RollBack { max_rollbacks: 2 };
    let mut t = Trainer::new(&data, cfg).unwrap();
    let initial = t.model().clone();
    let r1 = t.run_epoch(&mut ()).unwrap();
    assert!(r1.rolled_back && r1.train_loss.is_nan() && !r1.improved);
    assert_eq!(t.model(), &initial, "rolled back to the last good weights");
    let r2 = t.run_epoch(&mut ()).unwrap();
    assert!(r2.rolled_back);
    assert_eq!(r2.lr, 0.5e38);
    // Records with NaN / +∞ survive a checkpoint round trip.
    let ck = Checkpoint::from_bytes(&t.checkpoint().to_bytes().unwrap()).unwrap();
    assert_eq!(ck.rollbacks, 2);
    assert!(ck.records[1].train_loss.is_nan());
    assert_eq!(ck.records[1].best_val_loss, f64::INFINITY);
    assert_eq!(ck.best_val_loss, f64::INFINITY);
    assert_eq!(&ck.model, t.model());
    match t.run_epoch(&mut ()) {
        Err(ModelError::Diverged { epoch, .. }) => assert_eq!(epoch, 3),
        other => panic!("expected divergence, got {other:?}"),
    }
}

#[test]
fn split_and_normalisation() {
    let (train, val) = split_indices(100, 0.15, 3).unwrap();
    assert_eq!((train.len(), val.len()), (85, 15));
    let mut all: Vec<usize> = train.iter().chain(&val).copied().collect();
    all.sort_unstable();
    assert_eq!(all, (0..100).collect::<Vec<_>>());
    assert_eq!(
        split_indices(100, 0.15, 3).unwrap(),
        (train.clone(), val.clone())
    );
    assert_ne!(split_indices(100, 0.15, 4).unwrap().1, val);
    assert!(split_indices(1, 0.15, 0).is_err());

    let data = synthetic(6);
    let t = Trainer::new(&data, config(LossKind::Mse, 1)).unwrap();
    let (train, _) = t.split();
    let norm = Normalisation::fit(&data, train).unwrap();
    assert_eq!(&norm, t.normalisation());
    // Mean and std of the first feature over the training split, recomputed here.
    let vals: Vec<f64> = train
        .iter()
        .flat_map(|&r| {
            data.input(r)
                .unwrap()
                .chunks(F)
                .map(|c| f64::from(c[0]))
                .collect::<Vec<_>>()
        })
        .collect();
    let mean = vals.iter().sum::<f64>() / vals.len() as f64;
    let std =
        (vals.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / vals.len() as f64).sqrt();
    assert!((f64::from(norm.input_mean[0]) - mean).abs() < 1e-5);
    assert!((f64::from(norm.input_std[0]) - std).abs() < 1e-5);
}

#[test]
fn dataset_rejects_bad_data() {
    let mut x = vec![0.0f32; 3 * 4 * 2];
    let y = vec![0.0f32; 3 * 4];
    x[2 * 8 + 5] = f32::NAN;
    let e = Dataset::new(x, y.clone(), 3, 4, 2).unwrap_err().to_string();
    assert!(
        e.contains("inputs") && e.contains("row 2") && e.contains("index 5"),
        "{e}"
    );
    assert!(Dataset::new(vec![0.0; 23], y, 3, 4, 2).is_err());
    let bad = TrainConfig {
        val_fraction: 1.0,
        ..TrainConfig::default()
    };
    assert!(bad.validate().is_err());
    let bad = TrainConfig {
        loss: LossKind::Dilate {
            alpha: 0.5,
            gamma: -1.0,
        },
        ..TrainConfig::default()
    };
    assert!(bad.validate().is_err());
}

#[test]
fn model_files_sidecar_and_surrogate() {
    let data = synthetic(7);
    let mut t = Trainer::new(&data, config(LossKind::Mse, 2)).unwrap();
    t.run(&mut ()).unwrap();
    let mut manifest: ModelManifest = t.manifest("detachment", &["s", "c"]);
    let vm = t.validation_metrics(0.01, 0.01).unwrap();
    vm.insert_into(&mut manifest.metrics);
    assert!(vm.mse > 0.0 && vm.peak_error >= 0.0 && vm.peak_time_error >= 0.0);
    assert_eq!(manifest.metrics["mse"], vm.mse);
    manifest.dataset_hash = Some(format!("{:016x}", data.fingerprint()));
    let dir = std::env::temp_dir().join(format!("ftfof-model-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("fd.safetensors");
    save_model(&path, t.best_model(), &manifest).unwrap();
    let (model, m2) = load_model(&path).unwrap();
    assert_eq!(&model, t.best_model());
    assert_eq!(m2, manifest);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().contains("tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");

    // Surrogate: raw features → physical units, equal to normalise → forward → denormalise.
    let s = Surrogate::load(&path).unwrap();
    let (b, norm) = (4, t.normalisation().clone());
    let mut raw: Vec<f32> = (0..b)
        .flat_map(|r| data.input(r).unwrap().to_vec())
        .collect();
    let mut out = vec![0.0; b * T];
    s.predict(
        &raw,
        b,
        T,
        &mut out,
        &mut [GruWorkspace::new(), GruWorkspace::new()],
    )
    .unwrap();
    norm.normalise_inputs(&mut raw).unwrap();
    assert!(norm.normalise_inputs(&mut [0.0; 3]).is_err());
    assert!(data.input(N).is_none());
    assert!(Normalisation::fit(&data, &[N]).is_err());
    let mut want = vec![0.0; b * T];
    model
        .forward(&raw, b, T, &mut want, &mut GruWorkspace::new())
        .unwrap();
    norm.denormalise_outputs(&mut want);
    for (o, w) in out.iter().zip(&want) {
        assert!((o - w).abs() < 1e-5 * w.abs().max(1.0), "{o} vs {w}");
    }
    let target: Vec<f32> = (0..b)
        .flat_map(|r| data.target(r).unwrap().to_vec())
        .collect();
    let m = series_metrics(&out, &target, b, T, 0.01, 0.01).unwrap();
    assert!(m.mse > 0.0 && m.dtw >= 0.0 && m.dtw <= m.mse * T as f64 + 1e-9);

    // A sidecar that disagrees with the tensors is refused, naming the sidecar.
    let side = sidecar_path(&path);
    let mut bad = manifest.clone();
    bad.hidden_size = 9;
    std::fs::write(&side, serde_json::to_vec(&bad).unwrap()).unwrap();
    match load_model(&path) {
        Err(ModelError::Sidecar { path: p, why }) => {
            assert_eq!(p, side);
            assert!(why.contains("hidden_size 9"), "{why}");
        }
        other => panic!("{other:?}"),
    }
    let mut bad = manifest.clone();
    bad.normalisation.input_std = vec![1.0];
    std::fs::write(&side, serde_json::to_vec(&bad).unwrap()).unwrap();
    assert!(matches!(load_model(&path), Err(ModelError::Sidecar { .. })));
    std::fs::write(&side, b"{ not json").unwrap();
    assert!(matches!(load_model(&path), Err(ModelError::Sidecar { .. })));
    std::fs::remove_file(&side).unwrap();
    assert!(matches!(load_model(&path), Err(ModelError::Io { .. })));
    // Saving refuses a manifest that does not match the model.
    assert!(save_model(&path, t.best_model(), &bad).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn series_metrics_hand_case() {
    // pred [0, 1, 3, 1] vs target [0, 2, 2, 0], dt = 0.5 s.
    let m = series_metrics(
        &[0.0, 1.0, 3.0, 1.0],
        &[0.0, 2.0, 2.0, 0.0],
        1,
        4,
        0.5,
        0.01,
    )
    .unwrap();
    assert!((m.mse - 0.75).abs() < 1e-12);
    assert!((m.peak_error - 1.0).abs() < 1e-12);
    assert!((m.peak_error_pct - 50.0).abs() < 1e-9);
    assert!((m.peak_time_error - 0.5).abs() < 1e-12);
    // Best warping: 0↔0, 1↔2, 3↔2, 1↔0 costs 0 + 1 + 1 + 1 = 3; no path does better.
    assert!((m.dtw - 3.0).abs() < 1e-12, "{}", m.dtw);
    assert!(m.tdi >= 0.0);
    assert!(series_metrics(&[0.0; 3], &[0.0; 4], 1, 4, 0.5, 0.01).is_err());
    assert!(series_metrics(&[0.0; 4], &[0.0; 4], 1, 4, 0.0, 0.01).is_err());
}

#[test]
fn ensemble_members_share_the_split_and_bootstrap_their_training_rows() {
    let data = synthetic(3);
    let plain = Trainer::new(&data, config(LossKind::Mse, 1)).unwrap();
    let member = Trainer::new(
        &data,
        TrainConfig {
            seed: 99,
            split_seed: Some(7),
            bootstrap_seed: Some(1234),
            ..config(LossKind::Mse, 1)
        },
    )
    .unwrap();
    // Same validation rows (split seed 7 = the plain trainer's seed), same normalisation (fitted
    // on the split, not on the resample).
    assert_eq!(plain.split().1, member.split().1);
    assert_eq!(plain.normalisation(), member.normalisation());
    // The resample draws from the training split, keeps its size and repeats some rows: with
    // n = 51 rows, P(no repeat) = 51!/51^51 ≈ 1e-21.
    let (train, val) = member.split();
    assert_eq!(train.len(), plain.split().0.len());
    let mut plain_rows = plain.split().0.to_vec();
    plain_rows.sort_unstable();
    assert!(train.iter().all(|r| plain_rows.binary_search(r).is_ok()));
    assert!(train.iter().all(|r| !val.contains(r)));
    let mut distinct = train.to_vec();
    distinct.dedup();
    assert!(distinct.len() < train.len(), "no row repeated");
    // Different seed → different initial weights.
    assert_ne!(plain.model(), member.model());
    // The resample is a function of its seed.
    assert_eq!(
        ftfof_model::train::bootstrap_resample(&plain_rows, 5),
        ftfof_model::train::bootstrap_resample(&plain_rows, 5)
    );
    assert_ne!(
        ftfof_model::train::bootstrap_resample(&plain_rows, 5),
        ftfof_model::train::bootstrap_resample(&plain_rows, 6)
    );
}

#[test]
fn warm_start_continues_from_the_given_weights_and_normalisation() {
    let data = synthetic(3);
    let mut first = Trainer::new(&data, config(LossKind::Mse, 40)).unwrap();
    first.run(&mut ()).unwrap();
    let trained = first.best_model().clone();
    let norm = first.normalisation().clone();
    // A grown data set: the same trials plus others.
    let more = synthetic(4);
    let mut x = Vec::new();
    let mut y = Vec::new();
    for d in [&data, &more] {
        for r in 0..d.n_samples() {
            x.extend_from_slice(d.input(r).unwrap());
            y.extend_from_slice(d.target(r).unwrap());
        }
    }
    let grown = Dataset::new(x, y, 2 * N, T, F).unwrap();
    let cfg = TrainConfig {
        normalisation: Some(norm.clone()),
        ..config(LossKind::Mse, 5)
    };
    let warm = Trainer::warm_start(&grown, cfg.clone(), &trained).unwrap();
    assert_eq!(warm.model(), &trained);
    assert_eq!(warm.normalisation(), &norm);
    let cold = Trainer::new(&grown, config(LossKind::Mse, 5)).unwrap();
    // One epoch from the trained weights is far better than one from random weights.
    let mut warm = warm;
    let mut cold = cold;
    let w = warm.run_epoch(&mut ()).unwrap().val_loss;
    let c = cold.run_epoch(&mut ()).unwrap().val_loss;
    assert!(w < 0.5 * c, "warm {w} vs cold {c}");
    // A model of the wrong shape is refused.
    let small = Trainer::new(
        &grown,
        TrainConfig {
            hidden_size: 4,
            ..config(LossKind::Mse, 1)
        },
    )
    .unwrap();
    let e = Trainer::warm_start(&grown, cfg, small.model()).unwrap_err();
    assert!(e.to_string().contains("H = 4"), "{e}");
}
