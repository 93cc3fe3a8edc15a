//! Robot descriptions (URDF, parsed with urdf-rs) and the kinematic chains cut from them.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, UnitVector3, Vector3};

use crate::error::RobotError;

/// How a movable joint moves its child.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, within limits.
    Revolute,
    /// Rotation about the axis, unbounded.
    Continuous,
    /// Translation along the axis, within limits.
    Prismatic,
}

/// Position limits of a bounded joint, in radians or metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lowest position.
    pub lower: f64,
    /// Highest position.
    pub upper: f64,
}

/// One movable joint of a chain, with every fixed joint before it folded into its origin.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Name in the description.
    pub name: String,
    /// How it moves.
    pub kind: JointKind,
    /// Unit axis in the joint frame.
    pub axis: UnitVector3<f64>,
    /// Pose of the joint frame in the previous movable joint's frame (or the chain base).
    pub previous_from_joint: Isometry3<f64>,
    /// Position limits; `None` for continuous joints.
    pub limits: Option<Limits>,
    /// Speed limit, rad/s or m/s: positive and finite ([`RobotModel::chain`] refuses a
    /// joint without one).
    pub velocity_limit: f64,
}

impl Joint {
    /// The joint frame moved by position `q`: `joint_from_child`.
    #[must_use]
    pub fn motion(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Prismatic => {
                Isometry3::from_parts(Translation3::from(self.axis.into_inner() * q), UnitQuaternion::identity())
            }
            JointKind::Revolute | JointKind::Continuous => {
                Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&self.axis, q))
            }
        }
    }

    /// `q` clamped into the limits (continuous joints are left alone).
    #[must_use]
    pub fn clamp(&self, q: f64) -> f64 {
        self.limits.map_or(q, |l| q.clamp(l.lower, l.upper))
    }

    /// An error when `q` is not finite or lies outside the limits by more than `slack`.
    ///
    /// # Errors
    /// [`RobotError::NotFinite`] or [`RobotError::JointOutOfLimit`].
    pub fn check(&self, q: f64, slack: f64) -> Result<(), RobotError> {
        if !q.is_finite() {
            return Err(RobotError::NotFinite { joint: self.name.clone(), position: q });
        }
        match self.limits {
            Some(l) if q < l.lower - slack || q > l.upper + slack => Err(RobotError::JointOutOfLimit {
                joint: self.name.clone(),
                position: q,
                lower: l.lower,
                upper: l.upper,
            }),
            _ => Ok(()),
        }
    }
}

/// The movable joints from a base link to a tip link.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// Base link name.
    pub base: String,
    /// Tip link name.
    pub tip: String,
    /// Movable joints, base to tip.
    pub joints: Vec<Joint>,
    /// Pose of the tip in the last movable joint's child frame (fixed joints after it).
    pub last_from_tip: Isometry3<f64>,
}

impl Chain {
    /// Each movable joint's velocity limit, base to tip, rad/s (m/s for prismatic).
    #[must_use]
    pub fn velocity_limits(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.velocity_limit).collect()
    }

    /// Number of movable joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Joint names, base to tip.
    #[must_use]
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }

    /// An error unless `q` has one finite value per joint, each within limits (`slack` allowed).
    ///
    /// # Errors
    /// [`RobotError::JointCount`], [`RobotError::NotFinite`] or [`RobotError::JointOutOfLimit`].
    pub fn check(&self, what: &'static str, q: &[f64], slack: f64) -> Result<(), RobotError> {
        if q.len() != self.dof() {
            return Err(RobotError::JointCount { what, expected: self.dof(), got: q.len() });
        }
        self.joints.iter().zip(q).try_for_each(|(j, &v)| j.check(v, slack))
    }
}

/// A parsed robot description.
#[derive(Debug, Clone)]
pub struct RobotModel {
    /// Where it was read from (for error messages and for simulators that load it again).
    pub path: PathBuf,
    /// The description as urdf-rs parsed it.
    pub urdf: urdf_rs::Robot,
    /// Joints of types urdf-rs does not know (`screw`), read as fixed; a chain through one
    /// is refused.
    unsupported: Vec<(String, String)>,
    /// The text with those joints rewritten as fixed, when it has any.
    rewritten: Option<String>,
}

impl RobotModel {
    /// Reads a URDF file.
    ///
    /// # Errors
    /// [`RobotError::Urdf`] when the file cannot be read or parsed.
    pub fn from_file(path: &Path) -> Result<Self, RobotError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| RobotError::Urdf { path: path.to_path_buf(), message: format!("cannot read: {e}") })?;
        Self::from_str(&text, path)
    }

    /// Parses URDF text; `path` names it in errors.
    ///
    /// # Errors
    /// [`RobotError::Urdf`] when the text is not a robot description.
    pub fn from_str(text: &str, path: &Path) -> Result<Self, RobotError> {
        let (text, unsupported) = fix_unknown_joint_types(text);
        let urdf = urdf_rs::read_from_string(&text)
            .map_err(|e| RobotError::Urdf { path: path.to_path_buf(), message: e.to_string() })?;
        let rewritten = (!unsupported.is_empty()).then_some(text);
        Ok(Self { path: path.to_path_buf(), urdf, unsupported, rewritten })
    }

    /// The joints of types urdf-rs does not know (`screw`): name and type of each, in the
    /// order of the description.
    #[must_use]
    pub fn unsupported_joints(&self) -> &[(String, String)] {
        &self.unsupported
    }

    /// The description with those joints rewritten as fixed, as urdf-rs read it (what a
    /// simulator that does not know them either should load); `None` when it has none.
    #[must_use]
    pub fn rewritten(&self) -> Option<&str> {
        self.rewritten.as_deref()
    }

    /// Whether the description has a link of this name.
    #[must_use]
    pub fn has_link(&self, link: &str) -> bool {
        self.urdf.links.iter().any(|l| l.name == link)
    }

    /// The chain of movable joints from `base` down to `tip`.
    ///
    /// # Errors
    /// [`RobotError::MissingLink`], [`RobotError::NotAChain`], [`RobotError::UnsupportedJoint`]
    /// or [`RobotError::BadJoint`].
    pub fn chain(&self, base: &str, tip: &str) -> Result<Chain, RobotError> {
        for link in [base, tip] {
            if !self.has_link(link) {
                return Err(RobotError::MissingLink { path: self.path.clone(), link: link.to_owned() });
            }
        }
        let mut path = Vec::new();
        let mut link = tip;
        while link != base {
            // A chain visits each joint once at most; more means the joints form a loop.
            if path.len() > self.urdf.joints.len() {
                return Err(RobotError::NotAChain {
                    path: self.path.clone(),
                    base: base.to_owned(),
                    tip: tip.to_owned(),
                });
            }
            let Some(joint) = self.urdf.joints.iter().find(|j| j.child.link == link) else {
                return Err(RobotError::NotAChain {
                    path: self.path.clone(),
                    base: base.to_owned(),
                    tip: tip.to_owned(),
                });
            };
            path.push(joint);
            link = &joint.parent.link;
        }
        path.reverse();
        let mut joints = Vec::new();
        let mut pending = Isometry3::identity();
        for j in path {
            if let Some((_, kind)) = self.unsupported.iter().find(|(name, _)| *name == j.name) {
                return Err(self.unsupported_joint(&j.name, tip, kind));
            }
            let origin = self.pose(j)?;
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => {
                    pending *= origin;
                    continue;
                }
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Continuous => JointKind::Continuous,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                ref other => return Err(self.unsupported_joint(&j.name, tip, &format!("{other:?}").to_lowercase())),
            };
            let axis = Vector3::from(*j.axis.xyz);
            let axis = UnitVector3::try_new(axis, 1e-9)
                .filter(|_| axis.iter().all(|v| v.is_finite()))
                .ok_or_else(|| self.bad_joint(&j.name, "axis", format!("{axis:?} is not a non-zero finite vector")))?;
            let limits = (kind != JointKind::Continuous)
                .then_some(Limits { lower: j.limit.lower, upper: j.limit.upper })
                .map(|l| {
                    if !(l.lower.is_finite() && l.upper.is_finite()) {
                        Err(self.bad_joint(
                            &j.name,
                            "limit",
                            format!(
                                "lower {} and upper {}: finite values expected (a {} joint needs <limit lower upper>)",
                                l.lower,
                                l.upper,
                                if kind == JointKind::Prismatic { "prismatic" } else { "revolute" }
                            ),
                        ))
                    } else if l.lower <= l.upper {
                        Ok(l)
                    } else {
                        Err(self.bad_joint(
                            &j.name,
                            "limit",
                            format!("lower {} and upper {}: lower <= upper expected", l.lower, l.upper),
                        ))
                    }
                })
                .transpose()?;
            // Every timing divides by it: an absent <limit> reads as 0.
            if !(j.limit.velocity.is_finite() && j.limit.velocity > 0.0) {
                return Err(self.bad_joint(
                    &j.name,
                    "limit.velocity",
                    format!("{}: a positive velocity limit expected (<limit velocity=...>)", j.limit.velocity),
                ));
            }
            joints.push(Joint {
                name: j.name.clone(),
                kind,
                axis,
                previous_from_joint: pending * origin,
                limits,
                velocity_limit: j.limit.velocity,
            });
            pending = Isometry3::identity();
        }
        Ok(Chain { base: base.to_owned(), tip: tip.to_owned(), joints, last_from_tip: pending })
    }

    /// A joint's origin as an isometry; URDF `rpy` is roll about x, then pitch about y, then
    /// yaw about z, all about the fixed parent axes.
    fn pose(&self, j: &urdf_rs::Joint) -> Result<Isometry3<f64>, RobotError> {
        let (xyz, rpy) = (*j.origin.xyz, *j.origin.rpy);
        if xyz.iter().chain(&rpy).any(|v| !v.is_finite()) {
            return Err(self.bad_joint(&j.name, "origin", format!("xyz {xyz:?} rpy {rpy:?}: finite values expected")));
        }
        Ok(Isometry3::from_parts(
            Translation3::new(xyz[0], xyz[1], xyz[2]),
            UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
        ))
    }

    fn bad_joint(&self, joint: &str, field: &'static str, message: String) -> RobotError {
        RobotError::BadJoint { path: self.path.clone(), joint: joint.to_owned(), field, message }
    }

    fn unsupported_joint(&self, joint: &str, tip: &str, kind: &str) -> RobotError {
        RobotError::UnsupportedJoint {
            path: self.path.clone(),
            joint: joint.to_owned(),
            tip: tip.to_owned(),
            kind: kind.to_owned(),
        }
    }
}

/// Rewrites joints of types urdf-rs cannot parse (the PR2's `screw` joints on its motor
/// and lead-screw links) as fixed, and names them so that a chain through one is refused
/// instead of silently treated as rigid.
fn fix_unknown_joint_types(text: &str) -> (String, Vec<(String, String)>) {
    const KNOWN: [&str; 7] = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical"];
    let mut out = String::with_capacity(text.len());
    let mut unsupported = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find("<joint") {
        let Some(len) = rest[start..].find('>') else { break };
        let tag = &rest[start..start + len];
        out.push_str(&rest[..start]);
        match (attribute(tag, "type"), attribute(tag, "name")) {
            (Some(kind), Some(name)) if !KNOWN.contains(&kind) => {
                unsupported.push((name.to_owned(), kind.to_owned()));
                out.push_str(&tag.replacen(&format!("\"{kind}\""), "\"fixed\"", 1).replacen(
                    &format!("'{kind}'"),
                    "'fixed'",
                    1,
                ));
            }
            _ => out.push_str(tag),
        }
        rest = &rest[start + len..];
    }
    out.push_str(rest);
    (out, unsupported)
}

/// The value of `name="..."` (or single-quoted) inside one XML start tag.
fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let mut search = tag;
    while let Some(at) = search.find(name) {
        let before_ok = at > 0 && search.as_bytes()[at - 1].is_ascii_whitespace();
        let after = search[at + name.len()..].trim_start();
        if before_ok && let Some(value) = after.strip_prefix('=') {
            let value = value.trim_start();
            let quote = value.chars().next()?;
            if quote == '"' || quote == '\'' {
                let value = &value[1..];
                return value.find(quote).map(|end| &value[..end]);
            }
        }
        search = &search[at + name.len()..];
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINK: &str = r#"<robot name="t">
      <link name="a"/><link name="b"/><link name="c"/><link name="d"/><link name="m"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
        <origin xyz="0 0 1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="2"/></joint>
      <joint name="f" type="fixed"><parent link="b"/><child link="c"/><origin xyz="1 0 0"/></joint>
      <joint name="j2" type="prismatic"><parent link="c"/><child link="d"/>
        <axis xyz="1 0 0"/><limit lower="0" upper="0.5" effort="1" velocity="1"/></joint>
      <joint name="s" type="screw"><parent link="a"/><child link="m"/></joint>
    </robot>"#;

    #[test]
    fn chain_folds_fixed_joints_and_reads_screw_joints_as_refused() {
        let model = RobotModel::from_str(TWO_LINK, Path::new("t.urdf")).unwrap();
        let chain = model.chain("a", "d").unwrap();
        assert_eq!(chain.joint_names(), ["j1", "j2"]);
        assert!((chain.joints[1].previous_from_joint.translation.x - 1.0).abs() < 1e-12);
        assert_eq!(chain.joints[0].limits, Some(Limits { lower: -1.0, upper: 1.0 }));
        let err = model.chain("a", "m").unwrap_err();
        assert!(matches!(err, RobotError::UnsupportedJoint { ref kind, .. } if kind == "screw"), "{err}");
        assert!(matches!(model.chain("b", "a"), Err(RobotError::NotAChain { .. })));
        assert!(matches!(model.chain("a", "zz"), Err(RobotError::MissingLink { .. })));
    }

    #[test]
    fn bad_descriptions_name_the_file_and_field() {
        let err = RobotModel::from_str("<robot name='x'><link", Path::new("broken.urdf")).unwrap_err();
        assert!(err.to_string().contains("broken.urdf"), "{err}");
        let zero_axis = TWO_LINK.replace("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 0 0\"/>");
        let err = RobotModel::from_str(&zero_axis, Path::new("t.urdf")).unwrap().chain("a", "d").unwrap_err();
        assert!(matches!(err, RobotError::BadJoint { field: "axis", ref joint, .. } if joint == "j2"), "{err}");
        let swapped = TWO_LINK.replace("lower=\"-1\" upper=\"1\"", "lower=\"1\" upper=\"-1\"");
        let err = RobotModel::from_str(&swapped, Path::new("t.urdf")).unwrap().chain("a", "d").unwrap_err();
        assert!(matches!(err, RobotError::BadJoint { field: "limit", .. }), "{err}");
        // A joint without a speed limit would make every timed motion crawl.
        let still = TWO_LINK.replace("velocity=\"2\"", "velocity=\"0\"");
        let err = RobotModel::from_str(&still, Path::new("t.urdf")).unwrap().chain("a", "d").unwrap_err();
        assert!(
            matches!(err, RobotError::BadJoint { field: "limit.velocity", ref joint, .. } if joint == "j1"),
            "{err}"
        );
    }

    #[test]
    fn limits_are_checked_with_slack() {
        let model = RobotModel::from_str(TWO_LINK, Path::new("t.urdf")).unwrap();
        let chain = model.chain("a", "d").unwrap();
        assert!(chain.check("q", &[0.5, 0.25], 0.0).is_ok());
        assert!(matches!(chain.check("q", &[1.5, 0.25], 0.0), Err(RobotError::JointOutOfLimit { .. })));
        assert!(matches!(chain.check("q", &[0.0], 0.0), Err(RobotError::JointCount { expected: 2, got: 1, .. })));
        assert!(matches!(chain.check("q", &[f64::NAN, 0.0], 0.0), Err(RobotError::NotFinite { .. })));
    }
}
