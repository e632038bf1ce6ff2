//! The sample stage: the climbable trajectory set of a profile (`trajectories.csv`,
//! `sample_report.json`).

use crate::events::Ctx;
use crate::output::{num, write_csv, write_json};
use crate::say;
use ftfof_core::DECISION_VARIABLE_NAMES;
use ftfof_profile::{ClimbableSet, Profile, ProfileOrigin, sample_climbable};
use miette::{Result, miette};
use serde::Serialize;
use std::path::Path;

/// The settings of the sample stage.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleSettings {
    /// Climbable trajectories to keep (paper: 1000).
    pub n: usize,
    /// Seed of the draws.
    pub seed: u64,
    /// Give up after this many draws (default: 1000 per requested trajectory).
    pub max_draws: Option<usize>,
}

/// Draws the climbable set and writes it into `dir`, saying how many draws each rule rejected.
pub fn sample(ctx: &Ctx<'_>, p: &Profile, s: &SampleSettings, dir: &Path) -> Result<()> {
    let set = draw_set(p, s.n, s.seed, s.max_draws)?;
    write_climbable(p, &set, s.n, dir)?;
    say_set_summary(ctx, &set);
    say!(ctx, "wrote {}", dir.join("trajectories.csv").display());
    Ok(())
}

#[derive(Serialize)]
struct SampleReport<'a> {
    profile: &'a str,
    profile_origin: &'a ProfileOrigin,
    seed: u64,
    requested: usize,
    kept: usize,
    draws: usize,
    rejected: usize,
    rejection_rate: f64,
    rejections_by_rule: Vec<RuleCount<'a>>,
    note: &'static str,
}

#[derive(Serialize)]
struct RuleCount<'a> {
    rule: &'a str,
    draws_violating: usize,
}

fn set_rows(p: &Profile, set: &ClimbableSet) -> (Vec<String>, Vec<Vec<String>>) {
    let mut header: Vec<String> = vec!["id".into(), "draw".into(), "profile".into(), "seed".into()];
    header.extend(DECISION_VARIABLE_NAMES.iter().map(|n| format!("{n}_m")));
    header.extend(DECISION_VARIABLE_NAMES.iter().map(|n| format!("u_{n}")));
    for i in 0..16 {
        for a in ["x", "y", "z"] {
            header.push(format!("P{i}{a}_m"));
        }
    }
    header.extend(["d1_s", "d2_s", "d3_s"].map(String::from));
    let [d1, d2, d3] = p.durations.as_array();
    let rows = set
        .trajectories
        .iter()
        .map(|t| {
            let mut r = vec![
                t.id.to_string(),
                t.draw.to_string(),
                set.profile.clone(),
                set.seed.to_string(),
            ];
            r.extend(t.decision.0.iter().map(|v| num(*v)));
            r.extend(t.unit.iter().map(|v| num(*v)));
            for c in &t.control_points.0 {
                r.extend([num(c.x), num(c.y), num(c.z)]);
            }
            r.extend([num(d1), num(d2), num(d3)]);
            r
        })
        .collect();
    (header, rows)
}

/// Writes `trajectories.csv` and `sample_report.json` of a climbable set into `dir`.
pub fn write_climbable(
    p: &Profile,
    set: &ClimbableSet,
    requested: usize,
    dir: &Path,
) -> Result<()> {
    let (header, rows) = set_rows(p, set);
    write_csv(&dir.join("trajectories.csv"), &header, &rows)?;
    let report = SampleReport {
        profile: &p.name,
        profile_origin: &p.origin,
        seed: set.seed,
        requested,
        kept: set.trajectories.len(),
        draws: set.draws,
        rejected: set.rejected,
        rejection_rate: set.rejection_rate(),
        rejections_by_rule: set
            .rejections_by_rule
            .iter()
            .map(|(r, c)| RuleCount {
                rule: r,
                draws_violating: *c,
            })
            .collect(),
        note: "a rejected draw can violate several rules, so the per-rule counts may add up to more than `rejected`",
    };
    write_json(&dir.join("sample_report.json"), &report)
}

fn say_set_summary(ctx: &Ctx<'_>, set: &ClimbableSet) {
    say!(
        ctx,
        "kept {} climbable trajectories from {} draws ({} rejected, {:.1} %)",
        set.trajectories.len(),
        set.draws,
        set.rejected,
        100.0 * set.rejection_rate()
    );
    for (rule, count) in &set.rejections_by_rule {
        say!(ctx, "  {rule:32} violated by {count} draws");
    }
}

/// Draws the climbable set: `n` trajectories, at most `max_draws` draws (default 1000 per
/// trajectory).
pub fn draw_set(
    p: &Profile,
    n: usize,
    seed: u64,
    max_draws: Option<usize>,
) -> Result<ClimbableSet> {
    if n == 0 {
        return Err(miette!("--n must be at least 1"));
    }
    let budget = max_draws.unwrap_or(n.saturating_mul(1000));
    sample_climbable(p, n, seed, budget).map_err(|e| {
        miette!(
            help = "raise --max-draws, or relax the profile's constraints",
            "{e}"
        )
    })
}
