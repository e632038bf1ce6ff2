//! The hostile-input corpus: broken, truncated and corrupted files of every kind the `ftfof`
//! binary reads from outside, each with the error it must produce.
//!
//! Every case checks four things: a non-zero exit code (not a signal), no panic, a message that
//! names the file and its line or field and the rule that was broken (exact key phrases), and
//! no partial output (the output folder or file does not exist afterwards). Small hand-written
//! inputs live in `tests/hostile/`; corrupt variants of valid files are made here from files
//! the binary itself wrote (the built-in profile, a two-trial data set, an untrained model).

use std::path::{Path, PathBuf};

mod common;
use common::{ftfof, text, write_untrained_model};

/// The stored corpus of hand-written hostile inputs.
fn corpus(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/hostile")
        .join(name)
}

/// Runs `ftfof ARGS` in `cwd`, asserts that it is refused cleanly with every phrase of
/// `expect` in stderr and that none of `absent` exists afterwards; returns stderr.
fn refused(args: &[&str], cwd: &Path, expect: &[&str], absent: &[&str]) -> String {
    let o = ftfof(args, cwd);
    let (so, raw) = text(&o);
    // miette wraps long messages at the terminal width: join the lines before matching.
    let se = raw
        .replace('│', " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    eprintln!("ftfof {args:?}:\n{raw}");
    let code = o.status.code();
    assert!(
        code.is_some_and(|c| c != 0),
        "ftfof {args:?} must exit non-zero (got {:?}):\n{so}\n{raw}",
        o.status
    );
    assert!(!se.contains("panicked"), "ftfof {args:?} panicked:\n{raw}");
    for phrase in expect {
        assert!(
            se.contains(phrase),
            "ftfof {args:?}: stderr lacks {phrase:?}:\n{raw}"
        );
    }
    for out in absent {
        assert!(
            !cwd.join(out).exists(),
            "ftfof {args:?} left partial output {out}:\n{raw}"
        );
    }
    se
}

fn ok(args: &[&str], cwd: &Path) -> String {
    let o = ftfof(args, cwd);
    let (so, se) = text(&o);
    assert!(o.status.success(), "ftfof {args:?} failed:\n{so}\n{se}");
    so
}

fn builtin_toml(dir: &Path) -> String {
    let o = ftfof(&["profile", "show", "mst-m3f"], dir);
    assert!(o.status.success());
    String::from_utf8(o.stdout).unwrap()
}

/// 1-based line of the first line of `text` starting with `prefix`.
fn line_of(text: &str, prefix: &str) -> usize {
    text.lines()
        .position(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no line starts with {prefix:?}"))
        + 1
}

/// Replaces the first line starting with `prefix` by `with`.
fn replace_line(text: &str, prefix: &str, with: &str) -> String {
    let n = line_of(text, prefix) - 1;
    let mut out: Vec<&str> = text.lines().collect();
    out[n] = with;
    out.join("\n") + "\n"
}

/// Writes `toml` as `name` and asserts that `ftfof sample` refuses it with `expect`.
fn profile_refused(dir: &Path, name: &str, toml: &str, expect: &[&str]) -> String {
    std::fs::write(dir.join(name), toml).unwrap();
    refused(
        &["sample", "--profile", name, "--n", "5", "--out", "s"],
        dir,
        expect,
        &["s"],
    )
}

#[test]
fn broken_profiles_name_file_line_and_rule() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let good = builtin_toml(p);

    // Truncated in the middle of a line (an unterminated inline table).
    let cut = good.find("P10z = {").unwrap() + "P10z = { lower = \"max(h".len();
    let line = good[..cut].lines().count();
    profile_refused(
        p,
        "truncated.toml",
        &good[..cut],
        &[
            &format!("truncated.toml:{line}:"),
            "invalid profile: unclosed inline table, expected `}`",
        ],
    );

    // A misspelt key.
    let bad = good.replacen("samples = 100", "samples = 100\nsampels = 3", 1);
    let line = line_of(&bad, "sampels");
    profile_refused(
        p,
        "unknown.toml",
        &bad,
        &[&format!("unknown.toml:{line}:1"), "unknown field `sampels`"],
    );

    // A string where a number belongs.
    let bad = replace_line(&good, "samples", "samples = \"many\"");
    let line = line_of(&bad, "samples");
    profile_refused(
        p,
        "type.toml",
        &bad,
        &[
            &format!("type.toml:{line}:"),
            "invalid type: string \"many\", expected i64",
        ],
    );

    // NaN and a huge value.
    let bad = replace_line(&good, "duration_s", "duration_s = nan");
    let line = line_of(&bad, "duration_s");
    profile_refused(
        p,
        "nan.toml",
        &bad,
        &[
            &format!("nan.toml:{line}:"),
            "trajectory.duration_s must be a finite positive number, got NaN",
        ],
    );
    // l_f = 1e300 empties P10x's interval (printed as 1e300, not as 301 digits).
    let bad = replace_line(&good, "pad_length_m", "pad_length_m = 1e300");
    let line = line_of(&bad, "P10x");
    profile_refused(
        p,
        "huge.toml",
        &bad,
        &[
            &format!("huge.toml:{line}:"),
            "infeasible constraint set",
            "P10x",
            "`max(P5x, l_f)` = 1e300 m exceeds upper bound `P_pl_x` = 0.16 m",
        ],
    );

    // An infeasible constraint set: h_d above P_pl,z empties P5z's interval.
    let bad = good.replacen(
        "detachment_height_m = 0.009",
        "detachment_height_m = 0.07",
        1,
    );
    let line = line_of(&bad, "P5z");
    profile_refused(
        p,
        "infeasible.toml",
        &bad,
        &[
            &format!("infeasible.toml:{line}:"),
            "infeasible constraint set",
            "P5z",
            "0.07",
            "0.064",
            "transition point",
        ],
    );

    // A cycle between variables: P3x needs P4x and P4x needs P3x.
    let bad = replace_line(&good, "P3x", "P3x = { lower = \"P0x\", upper = \"P4x\" }");
    profile_refused(
        p,
        "cycle.toml",
        &bad,
        &[
            &format!("cycle.toml:{}:", line_of(&bad, "P3x")),
            "the bounds of P3x, P4x, P3z, P4z depend on each other in a cycle",
        ],
    );
}

#[test]
fn broken_study_files_name_the_key() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    for (file, expect) in [
        (
            "study_unknown_key.toml",
            &[
                "study_unknown_key.toml:5:",
                "invalid study file: unknown field `epoks`",
            ][..],
        ),
        (
            "study_wrong_type.toml",
            &[
                "study_wrong_type.toml:3:",
                "invalid study file: invalid type: string \"many\", expected usize",
            ][..],
        ),
        (
            "study_nan_lr.toml",
            &[
                "invalid setting in study file",
                "study_nan_lr.toml:3:1",
                "[train] lr: invalid argument lr: NaN must be finite and > 0",
            ][..],
        ),
    ] {
        let study = corpus(file);
        refused(
            &[
                "run",
                "--quick",
                "--study",
                study.to_str().unwrap(),
                "--out",
                "r",
            ],
            p,
            expect,
            &["r"],
        );
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// Copies the data set `base` to `name`, lets `corrupt` edit the text of `file` of its first
/// trial, and asserts that `ftfof import` refuses it with `expect` and writes nothing.
fn import_refused(
    p: &Path,
    name: &str,
    file: &str,
    corrupt: impl Fn(&str) -> String,
    expect: &[&str],
) {
    copy_dir(&p.join("base"), &p.join(name));
    let path = p.join(name).join("sample-00000").join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, corrupt(&text)).unwrap();
    let mut expect = expect.to_vec();
    let named = format!("sample-00000/{file}");
    expect.push(&named);
    refused(&["import", name], p, &expect, &[&format!("{name}/derived")]);
}

/// Sets field `col` of data line `k` (1-based file line `k + 1`) of a CSV text to `value`.
fn set_field(csv: &str, line: usize, col: usize, value: &str) -> String {
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let mut fields: Vec<&str> = lines[line - 1].split(',').collect();
    fields[col] = value;
    lines[line - 1] = fields.join(",");
    lines.join("\n") + "\n"
}

#[test]
fn corrupt_recordings_are_refused_with_file_and_line() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(&["sample", "--n", "2", "--seed", "3", "--out", "set"], p);
    ok(
        &[
            "acquire",
            "--set",
            "set/trajectories.csv",
            "--out",
            "base",
            "--quiet",
        ],
        p,
    );
    // Hand-edited files no longer match the manifest; drop it so each file's own rule fires.
    std::fs::remove_file(p.join("base/manifest.json")).unwrap();

    // Cut in the middle of a row: the error names that row's line and its field count, both
    // computed here from the file (its length depends on the recording).
    let cut_mid_row = |t: &str| {
        let cut = t.len() / 2;
        let cut = t[..cut].rfind(',').unwrap();
        t[..cut].to_string()
    };
    let force = std::fs::read_to_string(p.join("base/sample-00000/force.csv")).unwrap();
    let cut = cut_mid_row(&force);
    let line = cut.lines().count();
    let fields = cut.lines().last().unwrap().split(',').count();
    let expected = format!(
        "force.csv:{line}: {fields} fields, expected 6 (the file ends mid-line: truncated)"
    );
    import_refused(p, "truncated", "force.csv", cut_mid_row, &[&expected]);
    import_refused(
        p,
        "nan",
        "force.csv",
        |t| set_field(t, 11, 3, "NaN"),
        &["force.csv:11: column `fz_N` is NaN (NaN and Inf are not allowed)"],
    );
    import_refused(
        p,
        "inf",
        "force.csv",
        |t| set_field(t, 12, 1, "inf"),
        &[
            "force.csv:12",
            "column `fx_N` is inf (NaN and Inf are not allowed)",
        ],
    );
    import_refused(
        p,
        "empty",
        "force.csv",
        |t| t.lines().next().unwrap().to_string() + "\n",
        &["force.csv: 0 data rows: a recording needs at least 2"],
    );
    import_refused(
        p,
        "duplicate",
        "force.csv",
        |t| {
            let t0 = t.lines().nth(9).unwrap().split(',').next().unwrap();
            set_field(t, 11, 0, t0)
        },
        &["force.csv:11: time goes from 0.008 s (line 10) to 0.008 s: t_s must increase strictly"],
    );
    import_refused(
        p,
        "unit",
        "force.csv",
        |t| t.replacen("fz_N", "fz_kN", 1),
        &["force.csv:1: column `fz_kN` has the wrong unit: expected `fz_N`"],
    );
    import_refused(
        p,
        "meta_key",
        "meta.json",
        |t| {
            let mut v: serde_json::Value = serde_json::from_str(t).unwrap();
            v.as_object_mut().unwrap().remove("format_version");
            serde_json::to_string_pretty(&v).unwrap()
        },
        &["meta.json: no `format_version` string"],
    );
    import_refused(
        p,
        "meta_version",
        "meta.json",
        |t| {
            let mut v: serde_json::Value = serde_json::from_str(t).unwrap();
            v["format_version"] = "9.0".into();
            serde_json::to_string_pretty(&v).unwrap()
        },
        &["meta.json:12: format_version \"9.0\" is not supported: this importer reads 1.x"],
    );
    import_refused(
        p,
        "traj_truncated",
        "traj.csv",
        |t| t[..t.len() / 3].to_string(),
        &["traj.csv:366: 3 fields, expected 4 (the file ends mid-line: truncated)"],
    );
}

#[test]
fn broken_models_are_refused_before_optimising() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    write_untrained_model(&p.join("fd.safetensors"), 1, "detachment", 100);
    write_untrained_model(&p.join("fp.safetensors"), 2, "prepressure", 100);
    let optimize = |fd: &str, expect: &[&str]| {
        refused(
            &[
                "optimize",
                "--fd",
                fd,
                "--fp",
                "fp.safetensors",
                "--pop",
                "8",
                "--generations",
                "2",
                "--out",
                "o",
            ],
            p,
            expect,
            &["o"],
        )
    };
    // A sidecar whose hidden size does not match the weights.
    std::fs::copy(p.join("fd.safetensors"), p.join("shape.safetensors")).unwrap();
    let sidecar = std::fs::read_to_string(p.join("fd.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&sidecar).unwrap();
    v["hidden_size"] = 16.into();
    std::fs::write(p.join("shape.json"), v.to_string()).unwrap();
    optimize(
        "shape.safetensors",
        &["model sidecar shape.json: says input_size 5 / hidden_size 16, tensors have 5 / 8"],
    );

    // A truncated safetensors file.
    let bytes = std::fs::read(p.join("fd.safetensors")).unwrap();
    std::fs::write(p.join("cut.safetensors"), &bytes[..bytes.len() / 2]).unwrap();
    std::fs::copy(p.join("fd.json"), p.join("cut.json")).unwrap();
    optimize(
        "cut.safetensors",
        &["F_d model cut.safetensors: safetensors: incomplete metadata"],
    );

    // A header that claims more bytes than the file has.
    let mut huge = bytes.clone();
    huge[..8].copy_from_slice(&u64::MAX.to_le_bytes());
    std::fs::write(p.join("huge.safetensors"), &huge).unwrap();
    std::fs::copy(p.join("fd.json"), p.join("huge.json")).unwrap();
    optimize(
        "huge.safetensors",
        &["F_d model huge.safetensors: safetensors: header too large"],
    );

    // Valid files whose normalisation overflows every prediction to ±inf: named at the model,
    // not discovered as a NaN row of the Pareto front.
    std::fs::copy(p.join("fd.safetensors"), p.join("inf.safetensors")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&sidecar).unwrap();
    v["normalisation"]["output_mean"] = 3.4e38.into();
    v["normalisation"]["output_std"] = 3.4e38.into();
    std::fs::write(p.join("inf.json"), v.to_string()).unwrap();
    refused(
        &[
            "optimize",
            "--fd",
            "inf.safetensors",
            "--fp",
            "fp.safetensors",
            "--pop",
            "8",
            "--generations",
            "2",
            "--out",
            "o2",
        ],
        p,
        &[
            "force model F_d: predicted",
            "for trajectory 0 of the batch at step 0",
            "normalisation are not usable",
        ],
        &["o2/pareto.csv", "o2/checkpoint.json", "o2/selected.json"],
    );
}

#[test]
fn a_trajectory_with_15_control_points_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let t = corpus("trajectory_15_points.json");
    let t = t.to_str().unwrap();
    let expect = ["trajectory_15_points.json", "needs 16 points", "got 15"];
    refused(
        &[
            "export",
            "--profile",
            "mst-m3f",
            "--trajectory",
            t,
            "--out",
            "e",
        ],
        p,
        &expect,
        &["e"],
    );
    refused(
        &[
            "compare",
            "--profile",
            "mst-m3f",
            "--trajectory",
            t,
            "--out",
            "c",
        ],
        p,
        &expect,
        &["c"],
    );
}

#[test]
fn a_urdf_joint_without_limit_is_named() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let example =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../ftfof-kin/examples/mst_m3f_leg_limits.toml");
    let toml = std::fs::read_to_string(example).unwrap();
    let urdf = corpus("leg_missing_limit.urdf");
    let toml = toml.replacen(
        "urdf = \"mst_m3f_leg.urdf\"",
        &format!("urdf = {:?}", urdf.to_str().unwrap()),
        1,
    );
    profile_refused(
        p,
        "leg.toml",
        &toml,
        &[
            &format!("leg.toml:{}:", line_of(&toml, "urdf =")),
            "leg_missing_limit.urdf",
            "URDF joint `hip_pitch` (revolute) has no usable <limit lower/upper>",
        ],
    );
}

/// A URDF path that never ends is refused after 16 MiB (it used to exhaust memory).
#[cfg(unix)]
#[test]
fn an_endless_urdf_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let example =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../ftfof-kin/examples/mst_m3f_leg_limits.toml");
    let toml = std::fs::read_to_string(example).unwrap().replacen(
        "urdf = \"mst_m3f_leg.urdf\"",
        "urdf = \"/dev/zero\"",
        1,
    );
    profile_refused(
        p,
        "zero.toml",
        &toml,
        &[
            &format!("zero.toml:{}:", line_of(&toml, "urdf =")),
            "/dev/zero",
            "larger than 16 MiB: not a leg description",
        ],
    );
}

#[test]
fn a_sample_grid_too_large_for_memory_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let bad = replace_line(&builtin_toml(p), "samples", "samples = 1000000000000");
    profile_refused(
        p,
        "grid.toml",
        &bad,
        &[
            &format!("grid.toml:{}:", line_of(&bad, "samples")),
            "trajectory.samples must be at most 100000",
        ],
    );
}

/// A data set whose training would not fit in memory (here: a 100 000-step grid, where DILATE's
/// (steps + 2)² matrices need terabytes) is refused before training, with the estimate. Linux
/// only: the available memory is read from /proc/meminfo.
#[cfg(target_os = "linux")]
#[test]
fn training_too_large_for_memory_is_refused_up_front() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(&["sample", "--n", "10", "--seed", "5", "--out", "set"], p);
    ok(
        &[
            "acquire",
            "--set",
            "set/trajectories.csv",
            "--out",
            "data",
            "--quiet",
        ],
        p,
    );
    let grid = replace_line(&builtin_toml(p), "samples", "samples = 100000");
    std::fs::write(p.join("grid.toml"), grid).unwrap();
    let se = refused(
        &[
            "train",
            "--profile",
            "grid.toml",
            "--data",
            "data",
            "--target",
            "detachment",
            "--epochs",
            "1",
            "--out",
            "m",
            "--quiet",
        ],
        p,
        &[
            "training on 10 trials × 100000 steps (H = 64) needs about",
            "of memory, but only",
        ],
        &["m/fd.safetensors", "m/fd.checkpoint.safetensors"],
    );
    assert!(se.contains("TiB"), "{se}");
}

/// A long NSGA-II run is announced with an estimate from timing the initial population, before
/// the generations start (then Ctrl-C stops it with a checkpoint).
#[cfg(unix)]
#[test]
fn a_long_optimisation_is_announced_before_it_runs() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    write_untrained_model(&p.join("fd.safetensors"), 1, "detachment", 100);
    write_untrained_model(&p.join("fp.safetensors"), 2, "prepressure", 100);
    let mut child = Command::new(env!("CARGO_BIN_EXE_ftfof"))
        .args([
            "optimize",
            "--fd",
            "fd.safetensors",
            "--fp",
            "fp.safetensors",
            "--pop",
            "40",
            "--generations",
            "100000000",
            "--out",
            "o",
        ])
        .current_dir(p)
        .env("NO_COLOR", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let line = lines
        .find_map(|l| l.ok().filter(|l| l.starts_with("NSGA-II 40 x 100000000")))
        .expect("the estimate is announced");
    assert!(
        line.contains("one generation takes") && line.contains(" h in all"),
        "{line}"
    );
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait().unwrap();
    assert!(!out.success());
}

/// Makes `path` a sparse file of `len` bytes: as large as a real one to `stat`, free to create.
fn sparse(path: &Path, len: u64) {
    std::fs::File::create(path).unwrap().set_len(len).unwrap();
}

/// Every whole-file reader of outside input refuses a file over its limit, naming the file, its
/// size and the limit, before reading it (ftfof_core::fileio).
#[test]
fn files_over_their_size_limit_are_refused_naming_size_and_limit() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();

    // A profile of 17 MiB (16 MiB for TOML), and one that never ends (/dev/zero's metadata says
    // 0 bytes, so only the bounded read catches it).
    sparse(&p.join("big.toml"), 17 << 20);
    refused(
        &["sample", "--profile", "big.toml", "--n", "5", "--out", "s"],
        p,
        &[
            "cannot read profile file big.toml",
            "big.toml: its size 17 MiB is over the 16 MiB limit for a profile TOML file",
        ],
        &["s"],
    );
    #[cfg(unix)]
    refused(
        &["sample", "--profile", "/dev/zero", "--n", "5", "--out", "s"],
        p,
        &[
            "/dev/zero: its content (more than 16 MiB) is over the 16 MiB limit for a profile TOML file",
        ],
        &["s"],
    );

    // A study file.
    sparse(&p.join("study.toml"), (16 << 20) + 1);
    refused(
        &["run", "--quick", "--study", "study.toml", "--out", "r"],
        p,
        &[
            "cannot read study file study.toml",
            "its size 16.0 MiB (16777217 bytes) is over the 16 MiB limit for a study TOML file",
        ],
        &["r"],
    );

    // A recording CSV of 257 MiB (256 MiB for series), without and with a manifest listing it.
    ok(&["sample", "--n", "1", "--seed", "3", "--out", "set"], p);
    ok(
        &[
            "acquire",
            "--set",
            "set/trajectories.csv",
            "--out",
            "base",
            "--quiet",
        ],
        p,
    );
    copy_dir(&p.join("base"), &p.join("listed"));
    sparse(&p.join("listed/sample-00000/force.csv"), 257 << 20);
    refused(
        &["import", "listed"],
        p,
        &[
            "sample-00000/force.csv: its size 257 MiB is over the 256 MiB limit for a file of a recording",
        ],
        &["listed/derived"],
    );
    std::fs::remove_file(p.join("base/manifest.json")).unwrap();
    copy_dir(&p.join("base"), &p.join("unlisted"));
    sparse(&p.join("unlisted/sample-00000/imu.csv"), 257 << 20);
    refused(
        &["import", "unlisted"],
        p,
        &[
            "sample-00000/imu.csv: its size 257 MiB is over the 256 MiB limit for a recording CSV file",
        ],
        &["unlisted/derived"],
    );
    copy_dir(&p.join("base"), &p.join("meta"));
    sparse(&p.join("meta/sample-00000/meta.json"), 17 << 20);
    refused(
        &["import", "meta"],
        p,
        &[
            "sample-00000/meta.json: its size 17 MiB is over the 16 MiB limit for a recording's meta.json",
        ],
        &["meta/derived"],
    );

    // A model sidecar of 17 MiB, and weights of just over 1 GiB.
    write_untrained_model(&p.join("fd.safetensors"), 1, "detachment", 100);
    write_untrained_model(&p.join("fp.safetensors"), 2, "prepressure", 100);
    let optimize = |fd: &str, expect: &[&str]| {
        refused(
            &[
                "optimize",
                "--fd",
                fd,
                "--fp",
                "fp.safetensors",
                "--pop",
                "8",
                "--generations",
                "2",
                "--out",
                "o",
            ],
            p,
            expect,
            &["o"],
        )
    };
    std::fs::copy(p.join("fd.safetensors"), p.join("side.safetensors")).unwrap();
    sparse(&p.join("side.json"), 17 << 20);
    optimize(
        "side.safetensors",
        &["side.json: its size 17 MiB is over the 16 MiB limit for a model sidecar JSON file"],
    );
    sparse(&p.join("w.safetensors"), (1 << 30) + (1 << 20));
    std::fs::copy(p.join("fd.json"), p.join("w.json")).unwrap();
    optimize(
        "w.safetensors",
        &["w.safetensors: its size 1025 MiB is over the 1024 MiB limit for a model weights file"],
    );

    // A climbable set for acquisition.
    sparse(&p.join("set.csv"), 257 << 20);
    refused(
        &["acquire", "--set", "set.csv", "--out", "a", "--quiet"],
        p,
        &[
            "cannot read the trajectory set set.csv",
            "set.csv: its size 257 MiB is over the 256 MiB limit for a trajectory set CSV file",
        ],
        &["a"],
    );

    // A trajectory file.
    sparse(&p.join("t.json"), 17 << 20);
    refused(
        &["export", "--trajectory", "t.json", "--out", "e"],
        p,
        &["t.json: its size 17 MiB is over the 16 MiB limit for a trajectory file"],
        &["e"],
    );
}

/// `ftfof run` refuses, before the first stage (no run folder is made), a study whose training
/// would not fit in memory: a 100 000-step grid needs terabytes of DILATE matrices.
#[test]
fn a_run_whose_training_cannot_fit_in_memory_is_refused_before_any_stage() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let grid = replace_line(&builtin_toml(p), "samples", "samples = 100000");
    std::fs::write(p.join("grid.toml"), grid).unwrap();
    let se = refused(
        &["run", "--quick", "--profile", "grid.toml", "--out", "r"],
        p,
        &[
            "training on 200 trials × 100000 steps (H = 32, batch 32) needs about",
            "of memory, but only",
            "refusing before the first stage",
            "lower [sample] n",
        ],
        &["r"],
    );
    assert!(se.contains("TiB"), "{se}");
}

/// Finite recorded values whose derived features overflow (|a|² of a 1e200 m/s² reading) are
/// refused at import, naming the trial, file and quantity, instead of an infinite feature in
/// derived/features.csv.
#[test]
fn a_recording_whose_derived_features_overflow_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(&["sample", "--n", "2", "--seed", "3", "--out", "set"], p);
    ok(
        &[
            "acquire",
            "--set",
            "set/trajectories.csv",
            "--out",
            "base",
            "--quiet",
        ],
        p,
    );
    std::fs::remove_file(p.join("base/manifest.json")).unwrap();
    copy_dir(&p.join("base"), &p.join("overflow"));
    let imu = p.join("overflow/sample-00000/imu.csv");
    let text = std::fs::read_to_string(&imu).unwrap();
    std::fs::write(&imu, set_field(&text, 3, 3, "1e200")).unwrap();
    refused(
        &["import", "overflow"],
        p,
        &[
            "overflow/sample-00000/meta.json",
            // The body-acceleration envelope on the model grid (issue 17) is derived first.
            "derived body acceleration on the model grid is not finite at step 0 (t = 0 s): the values of imu.csv are too large",
        ],
        &["overflow/derived"],
    );
}
