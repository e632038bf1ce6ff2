//! Serial chains from URDF (feature `urdf`, parsed with urdf-rs): the joints on the path from
//! the base link to the foot link, in that order, with `<limit lower upper velocity>`; fixed
//! joints are folded into the transforms; profile overrides replace limits by joint name.

use crate::chain::{Frame, JointOverride, SerialChain};
use crate::error::KinError;
use crate::model::{Joint, JointKind};
use std::collections::HashMap;
use std::path::Path;

/// Joint types a URDF may name.
const URDF_TYPES: [&str; 7] = [
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

/// Attribute `attr="…"` of an XML start tag (a light scan used only to name a joint whose
/// type urdf-rs would reject with a less helpful message).
fn attribute<'a>(tag: &'a str, attr: &str) -> Option<&'a str> {
    let mut rest = tag;
    while let Some(pos) = rest.find(attr) {
        let before = rest[..pos].chars().last();
        let after = &rest[pos + attr.len()..];
        let after_trim = after.trim_start();
        if before.is_some_and(char::is_whitespace) && after_trim.starts_with('=') {
            let v = after_trim[1..].trim_start();
            let quote = v.chars().next()?;
            if quote == '"' || quote == '\'' {
                let body = &v[1..];
                return body.find(quote).map(|end| &body[..end]);
            }
            return None;
        }
        rest = after;
    }
    None
}

fn check_joint_types(text: &str, path: &str) -> Result<(), KinError> {
    let mut rest = text;
    while let Some(pos) = rest.find("<joint") {
        let tail = &rest[pos + 6..];
        let Some(end) = tail.find('>') else {
            return Err(KinError::Urdf {
                path: path.to_string(),
                message: "unterminated <joint> tag".into(),
            });
        };
        let tag = &tail[..end];
        if tag.starts_with(char::is_whitespace) {
            let name = attribute(tag, "name").unwrap_or("?");
            if let Some(kind) = attribute(tag, "type")
                && !URDF_TYPES.contains(&kind)
            {
                return Err(KinError::UnsupportedJointType {
                    joint: name.to_string(),
                    kind: kind.to_string(),
                });
            }
        }
        rest = &tail[end..];
    }
    Ok(())
}

/// Where a URDF chain starts and ends, and what the profile overrides.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UrdfChainSpec<'a> {
    /// Foot link name (the foot point is this link's origin).
    pub foot: &'a str,
    /// Base link name; `None` = the root link of the tree.
    pub base: Option<&'a str>,
    /// Limit overrides by joint name.
    pub overrides: Vec<(&'a str, JointOverride)>,
}

/// The largest URDF file [`SerialChain::from_urdf_file`] reads (16 MiB; a leg is a few KiB).
pub const MAX_URDF_BYTES: u64 = 16 << 20;

impl SerialChain {
    /// Reads a URDF file and builds the chain from `spec.base` to `spec.foot`.
    ///
    /// Files larger than [`MAX_URDF_BYTES`] are refused without reading them whole (a path such
    /// as `/dev/zero` would otherwise exhaust memory).
    pub fn from_urdf_file(path: &Path, spec: &UrdfChainSpec<'_>) -> Result<Self, KinError> {
        use std::io::Read;
        let err = |message: String| KinError::Urdf {
            path: path.display().to_string(),
            message,
        };
        let mut text = String::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_URDF_BYTES + 1).read_to_string(&mut text))
            .map_err(|e| err(format!("cannot read: {e}")))?;
        if text.len() as u64 > MAX_URDF_BYTES {
            return Err(err(format!(
                "larger than {} MiB: not a leg description",
                MAX_URDF_BYTES >> 20
            )));
        }
        Self::from_urdf_str(&text, &path.display().to_string(), spec)
    }

    /// Builds the chain from URDF text; `source` names it in messages.
    pub fn from_urdf_str(
        text: &str,
        source: &str,
        spec: &UrdfChainSpec<'_>,
    ) -> Result<Self, KinError> {
        check_joint_types(text, source)?;
        let robot = urdf_rs::read_from_string(text).map_err(|e| KinError::Urdf {
            path: source.to_string(),
            message: e.to_string(),
        })?;
        let links: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        let list = || links.join(", ");
        if !links.contains(&spec.foot) {
            return Err(KinError::UnknownLink {
                role: "foot",
                name: spec.foot.to_string(),
                available: list(),
            });
        }
        let by_child: HashMap<&str, &urdf_rs::Joint> = robot
            .joints
            .iter()
            .map(|j| (j.child.link.as_str(), j))
            .collect();
        let base = match spec.base {
            Some(b) => {
                if !links.contains(&b) {
                    return Err(KinError::UnknownLink {
                        role: "base",
                        name: b.to_string(),
                        available: list(),
                    });
                }
                b
            }
            None => {
                let roots: Vec<&str> = links
                    .iter()
                    .copied()
                    .filter(|l| !by_child.contains_key(l))
                    .collect();
                match roots.as_slice() {
                    [r] => *r,
                    _ => {
                        return Err(KinError::Urdf {
                            path: source.to_string(),
                            message: format!(
                                "cannot tell the base link: root links are [{}]; name one with `base`",
                                roots.join(", ")
                            ),
                        });
                    }
                }
            }
        };
        // Walk up from the foot to the base.
        let mut path = Vec::new();
        let mut link = spec.foot;
        while link != base {
            let Some(j) = by_child.get(link) else {
                return Err(KinError::Urdf {
                    path: source.to_string(),
                    message: format!(
                        "foot link `{}` is not below base link `{base}` (reached root `{link}`)",
                        spec.foot
                    ),
                });
            };
            path.push(*j);
            link = j.parent.link.as_str();
            if path.len() > robot.joints.len() {
                return Err(KinError::Urdf {
                    path: source.to_string(),
                    message: "the joint tree has a cycle".into(),
                });
            }
        }
        path.reverse();
        let mut joints = Vec::new();
        let mut origins = Vec::new();
        let mut axes = Vec::new();
        let mut pending = Frame::identity();
        for j in path {
            let origin = Frame::from_xyz_rpy(*j.origin.xyz, *j.origin.rpy);
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => {
                    pending = pending.compose(&origin);
                    continue;
                }
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    JointKind::Revolute
                }
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                ref other => {
                    return Err(KinError::UnsupportedJointType {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_ascii_lowercase(),
                    });
                }
            };
            let type_name = match j.joint_type {
                urdf_rs::JointType::Continuous => "continuous",
                urdf_rs::JointType::Prismatic => "prismatic",
                _ => "revolute",
            };
            let o = spec
                .overrides
                .iter()
                .find(|(n, _)| *n == j.name)
                .map(|(_, o)| *o)
                .unwrap_or_default();
            let continuous = j.joint_type == urdf_rs::JointType::Continuous;
            let lower = o
                .lower
                .unwrap_or(if continuous { f64::NAN } else { j.limit.lower });
            let upper = o
                .upper
                .unwrap_or(if continuous { f64::NAN } else { j.limit.upper });
            let vmax = o.vmax.unwrap_or(j.limit.velocity);
            if !(lower.is_finite() && upper.is_finite() && lower < upper) {
                return Err(KinError::MissingLimit {
                    joint: j.name.clone(),
                    kind: type_name.into(),
                    attribute: "lower/upper",
                    detail: if continuous {
                        "a continuous joint has no position limits".into()
                    } else {
                        format!("found lower = {lower}, upper = {upper}")
                    },
                });
            }
            if !(vmax.is_finite() && vmax > 0.0) {
                return Err(KinError::MissingLimit {
                    joint: j.name.clone(),
                    kind: type_name.into(),
                    attribute: "velocity",
                    detail: format!("found velocity = {vmax}"),
                });
            }
            joints.push(Joint {
                name: j.name.clone(),
                kind,
                lower,
                upper,
                max_rate: vmax,
            });
            origins.push(pending.compose(&origin));
            axes.push(*j.axis.xyz);
            pending = Frame::identity();
        }
        let names: Vec<&str> = joints.iter().map(|j| j.name.as_str()).collect();
        for (n, _) in &spec.overrides {
            if !names.contains(n) {
                return Err(KinError::UnknownJoint {
                    name: n.to_string(),
                    available: names.join(", "),
                });
            }
        }
        if joints.is_empty() {
            return Err(KinError::Urdf {
                path: source.to_string(),
                message: format!(
                    "no movable joint between base link `{base}` and foot link `{}`",
                    spec.foot
                ),
            });
        }
        SerialChain::new(joints, origins, axes, pending)
    }
}
