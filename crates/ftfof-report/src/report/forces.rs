//! Section "Predicted vs measured forces" (and the body acceleration, when the run has its model).

use super::*;

/// A trained F_d/F_p pair.
pub(super) struct Pair {
    pub(super) label: &'static str,
    pub(super) dir: &'static str,
    pub(super) fd: Surrogate,
    pub(super) fp: Surrogate,
}

pub(super) fn load_pair(
    run: &Run<'_>,
    dir: &'static str,
    label: &'static str,
) -> Result<Pair, String> {
    let d = run.dir.join(dir);
    if !d.is_dir() {
        return Err(format!("{dir}/ is missing"));
    }
    let load = |stem: &str| {
        let p = d.join(model_file_name(stem));
        Surrogate::load(&p).map_err(|e| format!("{}: {e}", rel(run.dir, &p)))
    };
    Ok(Pair {
        label,
        dir,
        fd: load(DETACHMENT_STEM)?,
        fp: load(PREPRESSURE_STEM)?,
    })
}

pub(super) fn predict(
    s: &Surrogate,
    inputs: &[f32],
    batch: usize,
    steps: usize,
) -> Result<Vec<f32>, String> {
    let mut out = vec![0f32; batch * steps];
    s.predict(inputs, batch, steps, &mut out, &mut [GruWorkspace::new()])
        .map_err(|e| e.to_string())?;
    Ok(out)
}

/// The trials a pair was trained on and the ones to show, with a sentence on how they were
/// chosen.
pub(super) fn force_trials(
    run: &Run<'_>,
    pair: &Pair,
) -> Result<(Dataset, Vec<usize>, String), String> {
    let n_steps = pair.fd.manifest().n_steps;
    if pair.fp.manifest().n_steps != n_steps {
        return Err(format!(
            "{}/: the F_d and F_p models have different grids ({} and {} steps)",
            pair.dir,
            n_steps,
            pair.fp.manifest().n_steps
        ));
    }
    let data = run.dir.join("data");
    if !data.is_dir() {
        return Err("data/ is missing (run `ftfof acquire`)".into());
    }
    let jitter_sigma = run
        .profile
        .as_ref()
        .map(|p| p.jitter_threshold_sigma)
        .unwrap_or(3.0);
    let report = import_dataset(
        &data,
        &ImportOptions {
            skip_bad: true,
            n_steps,
            jitter_sigma,
            flag_policy: FlagPolicy::ExcludeInvalid,
        },
    )
    .map_err(|e| format!("data/: {}", relative_msg(run.dir, &e.to_string())))?;
    // As `ftfof train` does: the climbable set only, baseline runs are for the comparison.
    let ds = Dataset {
        n_steps: report.dataset.n_steps,
        trials: report
            .dataset
            .trials
            .into_iter()
            .filter(|t| !t.id.starts_with(ftfof_platform::BASELINE_TRIAL_PREFIX))
            .collect(),
    };
    if ds.is_empty() {
        return Err("data/ holds no usable trial".into());
    }
    let inputs = ds.inputs_f32();
    let matches = |s: &Surrogate, target: Target| {
        s.manifest().dataset_hash.as_deref()
            == Some(dataset_hash(&inputs, &ds.targets_f32(target)).as_str())
    };
    let same = matches(&pair.fd, Target::Detachment) && matches(&pair.fp, Target::Prepressure);
    let training = pair.fd.manifest().training.clone();
    let pick = |v: &[usize]| -> Vec<usize> {
        if v.len() <= FORCE_TRAJECTORIES {
            v.to_vec()
        } else {
            vec![v[0], v[v.len() / 2], v[v.len() - 1]]
        }
    };
    match training {
        Some(cfg) if same && ds.len() >= 2 => {
            let (_, val) =
                split_indices(ds.len(), cfg.val_fraction, cfg.seed).map_err(|e| e.to_string())?;
            let why = format!(
                "validation trajectories of the trainer's seeded split (seed {}, {:.0} % of {} trials held out; the data set's hash matches the models' sidecars)",
                cfg.seed,
                cfg.val_fraction * 100.0,
                ds.len()
            );
            Ok((ds, pick(&val), why))
        }
        _ => {
            let all: Vec<usize> = (0..ds.len()).collect();
            let why = if same {
                "trajectories of data/ (the sidecar records no training split)".to_string()
            } else {
                "trajectories of data/ — not necessarily held out: data/ differs from the set the models were trained on (its hash does not match the sidecars)".to_string()
            };
            Ok((ds, pick(&all), why))
        }
    }
}

/// The force figures and a per-trajectory error table for the shown trials.
pub(super) fn forces(run: &Run<'_>) -> String {
    let mut s = para(
        "The surrogate models' predictions of the detachment force F_d(t) and the pre-pressure \
         F_p(t) against the platform's measurement, for a few trajectories the models were not \
         trained on. Solid blue: the DILATE-trained pair (models/); dashed orange: the MSE-trained \
         pair (models-mse/), when the run has one.",
    );
    let dilate = match load_pair(run, "models", "DILATE") {
        Ok(p) => p,
        Err(e) => return s + &na(&e),
    };
    let mse = load_pair(run, "models-mse", "MSE");
    let (ds, shown, why) = match force_trials(run, &dilate) {
        Ok(v) => v,
        Err(e) => return s + &na(&e),
    };
    let steps = ds.n_steps;
    let sub = Dataset {
        n_steps: steps,
        trials: shown.iter().map(|&i| ds.trials[i].clone()).collect(),
    };
    let inputs = sub.inputs_f32();
    let ids: Vec<String> = sub.trials.iter().map(|t| t.id.clone()).collect();
    s.push_str(&para(&format!("Shown: {} — {why}.", ids.join(", "))));
    let mut pairs: Vec<(&Pair, Vec<f32>, Vec<f32>)> = Vec::new();
    for p in std::iter::once(Ok(&dilate)).chain(std::iter::once(mse.as_ref())) {
        let p = match p {
            Ok(p) => p,
            Err(e) => {
                s.push_str(&na(&format!("the MSE pair ({e})")));
                continue;
            }
        };
        if p.fd.manifest().n_steps != steps || p.fp.manifest().n_steps != steps {
            s.push_str(&na(&format!(
                "the {} pair ({}/ was trained on another grid)",
                p.label, p.dir
            )));
            continue;
        }
        match (
            predict(&p.fd, &inputs, sub.len(), steps),
            predict(&p.fp, &inputs, sub.len(), steps),
        ) {
            (Ok(a), Ok(b)) => pairs.push((p, a, b)),
            (Err(e), _) | (_, Err(e)) => {
                s.push_str(&na(&format!("predictions of {}/: {e}", p.dir)));
            }
        }
    }
    let styles = [("#1f77b4", false), ("#ff7f0e", true)];
    let mut rows = Vec::new();
    s.push_str("<div class=\"figs\">\n");
    for (k, t) in sub.trials.iter().enumerate() {
        for (target, name, measured) in [("F_d", "fd", &t.fd_n), ("F_p", "fp", &t.fp_n)] {
            let mut chart = Chart::new(
                format!("{target}(t), {}", t.id),
                Axis::new("t", "s"),
                Axis::new(target, "N"),
            )
            .size(580.0, 320.0)
            .series(
                Series::line(
                    "measured (platform)",
                    t.t_s
                        .iter()
                        .copied()
                        .zip(measured.iter().copied())
                        .collect(),
                )
                .color("#222222")
                .width(2.2),
            );
            for (pi, (p, pd, pp)) in pairs.iter().enumerate() {
                let pred = if name == "fd" { pd } else { pp };
                let pk = &pred[k * steps..(k + 1) * steps];
                let (color, dashed) = styles[pi.min(1)];
                let mut ser = Series::line(
                    format!("predicted, {} ({}/)", p.label, p.dir),
                    t.t_s
                        .iter()
                        .copied()
                        .zip(pk.iter().map(|v| f64::from(*v)))
                        .collect(),
                )
                .color(color)
                .width(1.8);
                if dashed {
                    ser = ser.dashed();
                }
                chart = chart.series(ser);
                let target_f32: Vec<f32> = measured.iter().map(|v| *v as f32).collect();
                let dt = if t.t_s.len() > 1 {
                    t.t_s[1] - t.t_s[0]
                } else {
                    1.0
                };
                match series_metrics(pk, &target_f32, 1, steps, dt.max(1e-9), 0.01) {
                    Ok(m) => rows.push(vec![
                        t.id.clone(),
                        target.to_string(),
                        p.label.to_string(),
                        fmt_sig(m.mse, 4),
                        fmt_sig(m.peak_error, 4),
                        fmt_sig(m.peak_time_error, 3),
                    ]),
                    Err(e) => rows.push(vec![
                        t.id.clone(),
                        target.to_string(),
                        p.label.to_string(),
                        e.to_string(),
                        String::new(),
                        String::new(),
                    ]),
                }
            }
            s.push_str(&chart_or_na(
                line_chart(&chart),
                &format!("{target} of {}.", t.id),
            ));
        }
    }
    s.push_str("</div>\n");
    s.push_str(&body_acceleration(run, &sub));
    if !rows.is_empty() {
        s.push_str("<h3>Errors on the shown trajectories</h3>\n");
        s.push_str(&html_table(
            &[
                "trajectory",
                "force",
                "loss",
                "MSE (N²)",
                "peak error (N)",
                "peak time error (s)",
            ],
            &rows,
        ));
    }
    s
}

/// Predicted vs measured body acceleration of the shown trials, when the run has the
/// body-acceleration model (`models/fb.safetensors`, trained when the profile's objectives list
/// f_b1 or f_b2); nothing otherwise, so the paper's study's page is unchanged.
pub(super) fn body_acceleration(run: &Run<'_>, sub: &Dataset) -> String {
    let path = run.dir.join("models").join(model_file_name(BODY_STEM));
    if !path.exists() {
        return String::new();
    }
    let mut s = String::from("<h3>Body acceleration</h3>\n");
    s.push_str(&para(
        "The body-acceleration model fb (objectives f_b1, f_b2) against the platform's IMU: per \
         grid step the largest |a_body| of the IMU samples nearest to it (the envelope the model \
         is trained on; its maximum is the trial's whole-trial body jitter). The landing window \
         of f_b2 starts at T2 (dotted grey line).",
    ));
    let model = match Surrogate::load(&path) {
        Ok(m) => m,
        Err(e) => return s + &na(&format!("{}: {e}", rel(run.dir, &path))),
    };
    let steps = sub.n_steps;
    if model.manifest().n_steps != steps {
        return s + &na("models/fb.safetensors was trained on another grid");
    }
    let pred = match predict(&model, &sub.inputs_f32(), sub.len(), steps) {
        Ok(p) => p,
        Err(e) => return s + &na(&format!("predictions of models/fb.safetensors: {e}")),
    };
    let t2 = run
        .profile
        .as_ref()
        .ok()
        .map(|p| p.durations.end_times()[1]);
    let mut rows = Vec::new();
    s.push_str("<div class=\"figs\">\n");
    for (k, t) in sub.trials.iter().enumerate() {
        let Some(measured) = &t.fb_mps2 else {
            s.push_str(&na(&format!("{}: no imu.csv", t.id)));
            continue;
        };
        let pk: Vec<f64> = pred[k * steps..(k + 1) * steps]
            .iter()
            .map(|v| f64::from(*v))
            .collect();
        let mut chart = Chart::new(
            format!("|a_body|(t), {}", t.id),
            Axis::new("t", "s"),
            Axis::new("|a_body|", "m/s²"),
        )
        .size(580.0, 320.0)
        .series(
            Series::line(
                "measured (platform IMU, envelope)",
                t.t_s
                    .iter()
                    .copied()
                    .zip(measured.iter().copied())
                    .collect(),
            )
            .color("#222222")
            .width(2.2),
        )
        .series(
            Series::line(
                "predicted, fb (models/)",
                t.t_s.iter().copied().zip(pk.iter().copied()).collect(),
            )
            .color("#9467bd")
            .width(1.8),
        );
        if let Some(t2) = t2 {
            let top = measured.iter().chain(&pk).copied().fold(0.0f64, f64::max);
            chart = chart.series(
                Series::line("T2", vec![(t2, 0.0), (t2, top)])
                    .color("#999999")
                    .dashed(),
            );
        }
        let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let landing = |v: &[f64]| {
            t2.and_then(|t2| ftfof_core::objectives::landing_body_acceleration(v, &t.t_s, t2).ok())
        };
        rows.push(vec![
            t.id.clone(),
            fmt_sig(max(measured), 4),
            fmt_sig(max(&pk), 4),
            landing(measured)
                .map(|v| fmt_sig(v, 4))
                .unwrap_or_else(|| "–".into()),
            landing(&pk)
                .map(|v| fmt_sig(v, 4))
                .unwrap_or_else(|| "–".into()),
        ]);
        s.push_str(&chart_or_na(
            line_chart(&chart),
            &format!("Body acceleration of {}.", t.id),
        ));
    }
    s.push_str("</div>\n");
    if !rows.is_empty() {
        s.push_str(&html_table(
            &[
                "trajectory",
                "f_b1 measured (m/s²)",
                "f_b1 predicted (m/s²)",
                "f_b2 measured (m/s²)",
                "f_b2 predicted (m/s²)",
            ],
            &rows,
        ));
    }
    s
}
