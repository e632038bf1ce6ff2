//! Profiles as the study uses them: loading a built-in name or a file (errors located in the
//! file), the paper's published optimum, and the profile's description.

use crate::diagnostics::ProfileDiagnostic;
use crate::events::Ctx;
use crate::say;
use ftfof_core::fileio::{MAX_TEXT_BYTES, read_capped_to_string};
use ftfof_core::{DecisionVector, FootCurve, N_DECISION};
use ftfof_profile::{BUILTIN_PROFILES, Profile, ProfileOrigin, VariableKind, builtin_text};
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use std::path::Path;

/// The paper's published optima (mm), for the built-in profiles.
pub fn paper_optimum(profile: &Profile) -> Option<[f64; N_DECISION]> {
    match &profile.origin {
        ProfileOrigin::Builtin(n) if n == "mst-m3f" => Some([
            2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1,
        ]),
        ProfileOrigin::Builtin(n) if n == "mst-q" => Some([
            0.0, 0.0, 0.0, 65.0, 65.0, 65.0, 10.0, 15.0, 19.0, 15.0, 1.0, -38.34,
        ]),
        _ => None,
    }
}

/// Loads a profile given as a built-in name or a file path.
pub fn load_profile(arg: &str) -> Result<Profile> {
    let path = Path::new(arg);
    // A folder named like a built-in profile (a run folder `mst-m3f`, say) is not a profile
    // file: only a file, or an argument that can only be a path, is read from disk.
    if path.is_file() || arg.ends_with(".toml") || arg.contains(std::path::MAIN_SEPARATOR) {
        let text = read_capped_to_string(path, MAX_TEXT_BYTES, "a profile TOML file")
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot read profile file {}", path.display()))?;
        return Profile::from_toml(&text, ProfileOrigin::File(path.display().to_string()))
            .map_err(|e| ProfileDiagnostic::new(e, &path.display().to_string(), &text).into());
    }
    match builtin_text(arg) {
        Some(text) => Profile::from_toml(
            text,
            ProfileOrigin::Builtin(arg.to_ascii_lowercase().replace('_', "-")),
        )
        .map_err(|e| ProfileDiagnostic::new(e, &format!("built-in {arg}"), text).into()),
        None => {
            let names: Vec<&str> = BUILTIN_PROFILES.iter().map(|(n, _)| *n).collect();
            Err(miette!(
                help = "pass a built-in name or the path of a .toml profile (see `ftfof profile show mst-m3f`)",
                "no built-in profile `{arg}` and no such file; built-in profiles: {}",
                names.join(", ")
            ))
        }
    }
}

/// Metres as millimetres with three decimals, for messages.
pub fn mm(v: f64) -> String {
    format!("{:.3}", v * 1e3)
}

/// Describes a profile as the lines `ftfof profile check` and `ftfof run` print.
pub fn describe_profile(ctx: &Ctx<'_>, p: &Profile) {
    let origin = match &p.origin {
        ProfileOrigin::Builtin(n) => format!("built-in {n}"),
        ProfileOrigin::File(f) => f.clone(),
    };
    say!(ctx, "profile {} ({origin})", p.name);
    say!(
        ctx,
        "  start P0 = ({}, {}, {}) mm, landing P15 = ({}, {}, {}) mm",
        mm(p.start.x),
        mm(p.start.y),
        mm(p.start.z),
        mm(p.landing.x),
        mm(p.landing.y),
        mm(p.landing.z)
    );
    let [d1, d2, d3] = p.durations.as_array();
    say!(
        ctx,
        "  duration T = {} s (detachment {d1:.4} s, swing {d2:.4} s, adhesion {d3:.4} s), {} samples",
        p.durations.total(),
        p.samples
    );
    let source = match p.limits.source {
        ftfof_profile::schema::LimitsSource::Given => "given in the profile",
        ftfof_profile::schema::LimitsSource::Leg => "from the leg model",
    };
    say!(
        ctx,
        "  P_pl = ({}, {}) mm, V_pl = ({}, {}) m/s ({source})",
        mm(p.limits.position_m[0]),
        mm(p.limits.position_m[1]),
        p.limits.velocity_mps[0],
        p.limits.velocity_mps[1]
    );
    let f = &p.foot;
    say!(
        ctx,
        "  foot: l_f = {} mm, f_c = {} mm, h_s = {} mm, m_d = (l_d {} mm, h_d {} mm)",
        mm(f.pad_length_m),
        mm(f.min_bend_radius_m),
        mm(f.droop_height_m),
        mm(f.detachment_length_m),
        mm(f.detachment_height_m)
    );
    if let Some(leg) = &p.leg {
        use ftfof_kin::LegModel;
        say!(
            ctx,
            "  leg ({}): {}",
            leg.label,
            leg.chain.joint_names().join(", ")
        );
        for j in leg.chain.joints() {
            say!(
                ctx,
                "    {:12} q in [{:+.3}, {:+.3}] rad, |q_dot| <= {:.3} rad/s",
                j.name,
                j.lower,
                j.upper,
                j.max_rate
            );
        }
    }
    say!(
        ctx,
        "  decision variables in decode order ({} free):",
        p.free_variables().len()
    );
    for v in p.policy.decode_order() {
        let how = match &v.kind {
            VariableKind::Interval { lower, upper } => {
                format!("[{}, {}]", lower.source(), upper.source())
            }
            VariableKind::Fixed(e) => format!("= {}", e.source()),
        };
        say!(ctx, "    {:5} {how:60} {}", v.name(), v.rule);
    }
    let c = &p.constraints;
    let mut names = c.inequality_names();
    names.extend(
        c.equality_names()
            .into_iter()
            .map(|n| format!("{n} (f_s6 = 0)")),
    );
    say!(ctx, "  curve constraints: {}", names.join(", "));
    say!(
        ctx,
        "  objectives (priority order): {}",
        p.objectives
            .iter()
            .map(|o| o.code())
            .collect::<Vec<_>>()
            .join(", ")
    );
    say!(
        ctx,
        "  optimal pre-pressure a = {} N, f_s7 threshold m = {}",
        p.optimal_prepressure_n,
        p.jitter_threshold_sigma
    );
    say!(
        ctx,
        "  RHS alpha = {}, beta = {}; NSGA-II population {} x {} generations, seed {}",
        p.rhs_alpha,
        p.rhs_beta,
        p.optimizer.population,
        p.optimizer.generations,
        p.optimizer.seed
    );
}

/// Checks the paper's published optimum against the profile and says whether its rules and
/// curve constraints are met (a check of the profile against the paper).
pub fn report_reference(ctx: &Ctx<'_>, p: &Profile, opt_mm: &[f64; N_DECISION]) -> Result<()> {
    let dv = DecisionVector::from_mm(*opt_mm);
    let rules = p.policy.encode(&dv, 1e-12);
    let tr = p.trajectory(&dv).into_diagnostic()?;
    let (_, cv) = p.check(&tr).into_diagnostic()?;
    let s = tr.sample(20_001).into_diagnostic()?;
    say!(
        ctx,
        "  paper's published optimum: rules {}, curve constraints {}, max z = {} mm, max x = {} mm (20001 samples)",
        if rules.is_ok() { "met" } else { "BROKEN" },
        if cv.is_feasible() { "met" } else { "BROKEN" },
        mm(s.max_z()),
        mm(s.max_x())
    );
    Ok(())
}
