//! The profile's `[leg]` table resolved into a kinematic chain (ftfof-kin) located in the
//! trajectory frame, and the P_pl / V_pl computation behind `limits.source = "leg"`.

use crate::error::ProfileError;
use crate::origin::ProfileOrigin;
use crate::schema::LegSection;
#[cfg(feature = "urdf")]
use ftfof_kin::UrdfChainSpec;
use ftfof_kin::nalgebra::Vector3;
use ftfof_kin::{
    FootLimitsReport, IkOptions, KinError, LegModel, LimitOptions, SerialChain, TrajectoryFrame,
    foot_limits,
};
use serde::Serialize;
use std::ops::Range;
use std::path::PathBuf;
use toml::Spanned;

/// How the profile describes the chain.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum LegSource {
    /// Standard DH rows in the profile.
    Dh,
    /// A link table in the profile.
    Links,
    /// A URDF file (resolved path), with its foot and base links.
    Urdf {
        /// The file, resolved against the profile's directory.
        path: PathBuf,
        /// Foot link.
        foot: String,
        /// Base link (`None` = the URDF's root).
        base: Option<String>,
    },
}

/// A resolved `[leg]`: the chain, where it stands, and the limit-search settings.
#[derive(Debug, Clone)]
pub struct ProfileLeg {
    /// The profile's label for the leg (e.g. "illustrative … not the real MST-M3F").
    pub label: String,
    /// Where the chain came from.
    pub source: LegSource,
    /// The kinematic chain, base → foot.
    pub chain: SerialChain,
    /// The trajectory frame: stance foot P0 in the base frame and in the trajectory frame.
    pub frame: TrajectoryFrame,
    /// The stance configuration: IK of the stance foot (within the limits), rad or m.
    pub stance_joints: Vec<f64>,
    /// Settings of the P_pl / V_pl search (safety factors from `[limits]`).
    pub limit_options: LimitOptions,
    /// The computed limits when the profile uses `limits.source = "leg"` (computed once at
    /// load; `None` for `source = "given"`, see [`ProfileLeg::compute_limits`]).
    pub computed_limits: Option<FootLimitsReport>,
}

impl ProfileLeg {
    /// Runs the P_pl / V_pl search (a few ms in release builds for a 3-joint leg).
    pub fn compute_limits(&self) -> Result<FootLimitsReport, KinError> {
        foot_limits(&self.chain, &self.frame, &self.limit_options)
    }

    /// The computed limits if the profile already has them, else computes them.
    pub fn limits(&self) -> Result<FootLimitsReport, KinError> {
        match &self.computed_limits {
            Some(r) => Ok(r.clone()),
            None => self.compute_limits(),
        }
    }
}

fn span_of<T>(s: &Spanned<T>) -> Option<Range<usize>> {
    let r = s.span();
    if r.start == 0 && r.end == 0 {
        None
    } else {
        Some(r)
    }
}

/// Resolves `[leg]`; `start_m` is P0 in the trajectory frame.
pub(crate) fn resolve_leg(
    sec: &LegSection,
    origin: &ProfileOrigin,
    start_m: [f64; 3],
    position_safety: f64,
    velocity_safety: f64,
) -> Result<ProfileLeg, ProfileError> {
    let stance = *sec.stance_foot_m.get_ref();
    if stance.iter().any(|v| !v.is_finite()) {
        return Err(ProfileError::at(
            format!("leg.stance_foot_m must be finite, got {stance:?}"),
            span_of(&sec.stance_foot_m),
        ));
    }
    let overrides: Vec<(&str, ftfof_kin::JointOverride)> = sec
        .overrides
        .iter()
        .map(|(k, v)| (k.as_str(), *v.get_ref()))
        .collect();
    let override_span = |name: &str| sec.overrides.get(name).and_then(span_of);
    let given = [sec.dh.is_some(), sec.links.is_some(), sec.urdf.is_some()]
        .iter()
        .filter(|b| **b)
        .count();
    if given != 1 {
        return Err(ProfileError::at(
            format!(
                "[leg] needs exactly one of `dh`, `links` or `urdf`, got {given}"
            ),
            span_of(&sec.stance_foot_m),
        )
        .with_help("dh = [{ name, a, alpha, d, offset, lower, upper, vmax }, …], links = [{ name, xyz, rpy, axis, lower, upper, vmax }, …] with foot_offset_m, or urdf = \"leg.urdf\" with foot = \"<link>\""));
    }
    if sec.urdf.is_none() {
        for (what, s) in [("foot", &sec.foot), ("base", &sec.base)] {
            if let Some(s) = s {
                return Err(ProfileError::at(
                    format!("leg.{what} names a URDF link; it needs `urdf = \"…\"`"),
                    span_of(s),
                ));
            }
        }
    }
    if sec.links.is_none()
        && let Some(f) = &sec.foot_offset_m
    {
        return Err(ProfileError::at(
            "leg.foot_offset_m belongs to a link table (`links = […]`)",
            span_of(f),
        ));
    }
    // Maps a chain error to the row / override / field it concerns.
    let row_span = |joint: &str| -> Option<Range<usize>> {
        if let Some(rows) = &sec.dh {
            return rows
                .get_ref()
                .iter()
                .find(|r| r.get_ref().name == joint)
                .and_then(span_of)
                .or_else(|| span_of(rows));
        }
        if let Some(rows) = &sec.links {
            return rows
                .get_ref()
                .iter()
                .find(|r| r.get_ref().name == joint)
                .and_then(span_of)
                .or_else(|| span_of(rows));
        }
        None
    };
    let chain_err = |e: KinError, fallback: Option<Range<usize>>| -> ProfileError {
        let span = match &e {
            KinError::InvalidJoint { joint, .. }
            | KinError::MissingLimit { joint, .. }
            | KinError::UnsupportedJointType { joint, .. } => override_span(joint)
                .or_else(|| row_span(joint))
                .or(fallback.clone()),
            KinError::UnknownJoint { name, .. } => override_span(name).or(fallback.clone()),
            KinError::UnknownLink { role: "foot", .. } => {
                sec.foot.as_ref().and_then(span_of).or(fallback.clone())
            }
            KinError::UnknownLink { role: "base", .. } => {
                sec.base.as_ref().and_then(span_of).or(fallback.clone())
            }
            _ => fallback.clone(),
        };
        ProfileError::at(format!("[leg]: {e}"), span)
    };
    let (chain, source) = if let Some(rows) = &sec.dh {
        let rows_plain: Vec<ftfof_kin::DhRow> =
            rows.get_ref().iter().map(|r| r.get_ref().clone()).collect();
        let c = SerialChain::from_dh(&rows_plain)
            .and_then(|c| c.with_overrides(overrides.iter().copied()))
            .map_err(|e| chain_err(e, span_of(rows)))?;
        (c, LegSource::Dh)
    } else if let Some(rows) = &sec.links {
        let rows_plain: Vec<ftfof_kin::LinkRow> =
            rows.get_ref().iter().map(|r| r.get_ref().clone()).collect();
        let offset = sec
            .foot_offset_m
            .as_ref()
            .map(|s| *s.get_ref())
            .unwrap_or([0.0; 3]);
        let c = SerialChain::from_links(&rows_plain, offset)
            .and_then(|c| c.with_overrides(overrides.iter().copied()))
            .map_err(|e| chain_err(e, span_of(rows)))?;
        (c, LegSource::Links)
    } else if let Some(urdf) = &sec.urdf {
        urdf_chain(sec, urdf, origin, &overrides, &chain_err)?
    } else {
        return Err(ProfileError::new(
            "[leg] needs exactly one of `dh`, `links` or `urdf`",
        ));
    };
    // The stance foot must be reachable within the limits.
    let seeds: Vec<Vec<f64>> = match &sec.stance_joints {
        None => Vec::new(),
        Some(s) => {
            chain
                .check_joints(s.get_ref())
                .map_err(|e| ProfileError::at(format!("leg.stance_joints: {e}"), span_of(s)))?;
            vec![s.get_ref().clone()]
        }
    };
    let sol = chain
        .inverse(Vector3::from(stance), &seeds, &IkOptions::default())
        .map_err(|e| {
            ProfileError::at(
                format!("leg.stance_foot_m: the stance foot is not reachable: {e}"),
                span_of(&sec.stance_foot_m),
            )
        })?;
    let mut limit_options = LimitOptions {
        position_safety,
        velocity_safety,
        ..LimitOptions::default()
    };
    if let Some(g) = &sec.grid_per_joint {
        let v = *g.get_ref();
        if !(2..=1000).contains(&v) {
            return Err(ProfileError::at(
                format!("leg.grid_per_joint must be in 2..=1000, got {v}"),
                span_of(g),
            ));
        }
        limit_options.grid_per_joint = Some(v as usize);
    }
    Ok(ProfileLeg {
        label: sec.label.clone(),
        source,
        chain,
        frame: TrajectoryFrame {
            stance_foot_m: stance,
            start_m,
        },
        stance_joints: sol.joints,
        limit_options,
        computed_limits: None,
    })
}

/// The `urdf = "…"` branch of [`resolve_leg`].
#[cfg(feature = "urdf")]
fn urdf_chain(
    sec: &LegSection,
    urdf: &Spanned<String>,
    origin: &ProfileOrigin,
    overrides: &[(&str, ftfof_kin::JointOverride)],
    chain_err: &dyn Fn(KinError, Option<Range<usize>>) -> ProfileError,
) -> Result<(SerialChain, LegSource), ProfileError> {
    let Some(foot) = &sec.foot else {
        return Err(ProfileError::at(
            "leg.urdf needs `foot = \"<link name>\"` (the link whose origin is the foot point)",
            span_of(urdf),
        ));
    };
    let rel = PathBuf::from(urdf.get_ref());
    let path = if rel.is_absolute() {
        rel
    } else {
        match origin {
            ProfileOrigin::File(f) => std::path::Path::new(f)
                .parent()
                .map(|d| d.join(&rel))
                .unwrap_or(rel),
            ProfileOrigin::Builtin(name) => {
                return Err(ProfileError::at(
                    format!(
                        "leg.urdf = \"{}\" is relative, but the built-in profile `{name}` has no directory to resolve it against",
                        urdf.get_ref()
                    ),
                    span_of(urdf),
                )
                .with_help("copy the profile to a file next to the URDF (`ftfof profile show …`) or give an absolute path"));
            }
        }
    };
    let spec = UrdfChainSpec {
        foot: foot.get_ref(),
        base: sec.base.as_ref().map(|b| b.get_ref().as_str()),
        overrides: overrides.to_vec(),
    };
    let c = SerialChain::from_urdf_file(&path, &spec).map_err(|e| chain_err(e, span_of(urdf)))?;
    Ok((
        c,
        LegSource::Urdf {
            path,
            foot: foot.get_ref().clone(),
            base: sec.base.as_ref().map(|b| b.get_ref().clone()),
        },
    ))
}

/// Without the `urdf` feature a URDF leg is a clear error.
#[cfg(not(feature = "urdf"))]
fn urdf_chain(
    _sec: &LegSection,
    urdf: &Spanned<String>,
    _origin: &ProfileOrigin,
    _overrides: &[(&str, ftfof_kin::JointOverride)],
    _chain_err: &dyn Fn(KinError, Option<Range<usize>>) -> ProfileError,
) -> Result<(SerialChain, LegSource), ProfileError> {
    Err(ProfileError::at(
        "leg.urdf: this build has no URDF support (cargo feature `urdf` of ftfof-profile)",
        span_of(urdf),
    ))
}
