//! URDF loading (urdf-rs) into a checked description of a serial arm.
//!
//! Supported: one root link, a chain of `revolute` or `continuous` joints, each moving link
//! with an `<inertial>` of positive mass, and a tail of `fixed` joints to mass-less frames
//! (the handle or stylus: the end effector, where the F/T sensor sits). Anything else
//! (prismatic, planar, floating joints, branches, missing links, non-finite numbers, a
//! massive link on a fixed joint) is refused with an error naming the element.

use std::fmt;

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

/// Why a URDF file could not be used. Each variant names the offending element.
#[derive(Debug, Clone, PartialEq)]
pub enum UrdfError {
    /// The file could not be read.
    Io {
        /// The file.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// urdf-rs could not parse the XML (its message names the element where it can).
    Parse(String),
    /// A joint or link element is present but not usable here.
    Element {
        /// `joint` or `link` (or `robot`).
        kind: &'static str,
        /// The element's `name` attribute.
        name: String,
        /// What is wrong with it.
        message: String,
    },
}

impl UrdfError {
    fn joint(name: &str, message: impl Into<String>) -> Self {
        UrdfError::Element {
            kind: "joint",
            name: name.to_string(),
            message: message.into(),
        }
    }
    fn link(name: &str, message: impl Into<String>) -> Self {
        UrdfError::Element {
            kind: "link",
            name: name.to_string(),
            message: message.into(),
        }
    }
    /// The name of the element the error is about, if any.
    pub fn element(&self) -> Option<&str> {
        match self {
            UrdfError::Element { name, .. } => Some(name),
            _ => None,
        }
    }
}

impl fmt::Display for UrdfError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            UrdfError::Io { path, message } => write!(f, "cannot read URDF `{path}`: {message}"),
            UrdfError::Parse(m) => write!(f, "malformed URDF: {m}"),
            UrdfError::Element {
                kind,
                name,
                message,
            } => write!(f, "URDF {kind} `{name}`: {message}"),
        }
    }
}

impl std::error::Error for UrdfError {}

/// A collision shape of a link, in URDF's conventions (cylinder and capsule along the z
/// axis of their origin frame).
#[derive(Debug, Clone, PartialEq)]
pub enum CollisionShape {
    /// Box with full side lengths (m).
    Box([f64; 3]),
    /// Cylinder of radius and length (m).
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Length (m).
        length: f64,
    },
    /// Capsule of radius and cylinder length (m).
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Length of the cylindrical part (m).
        length: f64,
    },
    /// Sphere of radius (m).
    Sphere(f64),
    /// A mesh (its file name): loaded but not supported by the plant.
    Mesh(String),
}

fn collision_shapes(
    link: &urdf_rs::Link,
    pose_in_link: &Isometry3<f64>,
) -> Result<Vec<(Isometry3<f64>, CollisionShape)>, UrdfError> {
    let mut out = Vec::new();
    for c in &link.collision {
        if !finite(&c.origin.xyz.0) || !finite(&c.origin.rpy.0) {
            return Err(UrdfError::link(&link.name, "non-finite <collision> origin"));
        }
        let shape = match &c.geometry {
            urdf_rs::Geometry::Box { size } => CollisionShape::Box(size.0),
            urdf_rs::Geometry::Cylinder { radius, length } => CollisionShape::Cylinder {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Capsule { radius, length } => CollisionShape::Capsule {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Sphere { radius } => CollisionShape::Sphere(*radius),
            urdf_rs::Geometry::Mesh { filename, .. } => CollisionShape::Mesh(filename.clone()),
        };
        let dims: Vec<f64> = match &shape {
            CollisionShape::Box(s) => s.to_vec(),
            CollisionShape::Cylinder { radius, length }
            | CollisionShape::Capsule { radius, length } => vec![*radius, *length],
            CollisionShape::Sphere(r) => vec![*r],
            CollisionShape::Mesh(_) => vec![],
        };
        if dims.iter().any(|d| !(d.is_finite() && *d >= 0.0)) {
            return Err(UrdfError::link(
                &link.name,
                "<collision> sizes must be finite and >= 0",
            ));
        }
        out.push((pose_in_link * pose(&c.origin), shape));
    }
    Ok(out)
}

/// One actuated (revolute) joint of the chain and the link it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmJoint {
    /// Joint name.
    pub name: String,
    /// Pose of the joint frame in the parent link's frame (`<origin>`); for a joint after a
    /// locked one this includes the locked rotation.
    pub origin: Isometry3<f64>,
    /// Unit rotation axis in the joint frame (`<axis>`).
    pub axis: Vector3<f64>,
    /// Position limits (rad); `None` for a continuous joint.
    pub limits: Option<(f64, f64)>,
    /// Effort limit (N m); `f64::INFINITY` when not given.
    pub effort: f64,
    /// Viscous damping (N m s/rad), `<dynamics damping>`.
    pub damping: f64,
    /// Coulomb friction (N m), `<dynamics friction>`.
    pub friction: f64,
    /// Name of the moved link.
    pub link: String,
    /// Mass of the moved link (kg), including links fixed to it by locked joints.
    pub mass: f64,
    /// COM of the moved link in its frame (m).
    pub com: Vector3<f64>,
    /// Inertia tensor about the COM in the link frame (kg m^2).
    pub inertia: Matrix3<f64>,
    /// Collision shapes in the link frame (including links fixed to it).
    pub collisions: Vec<(Isometry3<f64>, CollisionShape)>,
}

/// A checked serial arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmDescription {
    /// Robot name.
    pub name: String,
    /// Root (fixed base) link name.
    pub base: String,
    /// The actuated joints from the base outwards.
    pub joints: Vec<ArmJoint>,
    /// End-effector frame (the last fixed frame) in the last moving link's frame.
    pub end_effector: Isometry3<f64>,
    /// End-effector link name.
    pub end_effector_link: String,
}

impl ArmDescription {
    /// Number of actuated joints.
    pub fn ndofs(&self) -> usize {
        self.joints.len()
    }
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [r, pi, ya] = p.rpy.0;
    // URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, pi, ya),
    )
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Parses and checks a URDF document. `lock` lists joints to lock (joint name, angle in
/// rad): they become fixed at that angle, their link's mass moves to the parent link.
pub fn parse_arm(xml: &str, lock: &[(&str, f64)]) -> Result<ArmDescription, UrdfError> {
    let robot = urdf_rs::read_from_string(xml).map_err(|e| UrdfError::Parse(e.to_string()))?;
    for (name, angle) in lock {
        if !angle.is_finite() {
            return Err(UrdfError::joint(name, "lock angle is not finite"));
        }
        if !robot.joints.iter().any(|j| j.name == *name) {
            return Err(UrdfError::joint(name, "cannot lock: no such joint"));
        }
    }
    for j in &robot.joints {
        let origin_ok = finite(&j.origin.xyz.0) && finite(&j.origin.rpy.0);
        if !origin_ok || !finite(&j.axis.xyz.0) {
            return Err(UrdfError::joint(&j.name, "non-finite origin or axis"));
        }
        for side in [&j.parent.link, &j.child.link] {
            if !robot.links.iter().any(|l| &l.name == side) {
                return Err(UrdfError::joint(
                    &j.name,
                    format!("refers to a missing link `{side}`"),
                ));
            }
        }
    }
    // Root: the link that is nobody's child.
    let roots: Vec<&urdf_rs::Link> = robot
        .links
        .iter()
        .filter(|l| !robot.joints.iter().any(|j| j.child.link == l.name))
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(UrdfError::Element {
                kind: "robot",
                name: robot.name.clone(),
                message: "no root link (the joints form a loop)".into(),
            });
        }
        _ => {
            return Err(UrdfError::link(
                &roots[1].name,
                format!("a second root link besides `{}`", roots[0].name),
            ));
        }
    };
    let link_of = |name: &str| robot.links.iter().find(|l| l.name == name);

    let mut joints: Vec<ArmJoint> = Vec::new();
    let mut current = root.name.clone();
    // Pose of the current link's frame in the frame of the last moving link (or the base),
    // accumulated over fixed and locked joints.
    let mut offset = Isometry3::identity();
    let mut visited = 0usize;
    loop {
        let children: Vec<&urdf_rs::Joint> = robot
            .joints
            .iter()
            .filter(|j| j.parent.link == current)
            .collect();
        let j = match children.as_slice() {
            [] => break,
            [j] => *j,
            _ => {
                return Err(UrdfError::link(
                    &current,
                    format!(
                        "branches into joints `{}` and `{}`: only serial chains are supported",
                        children[0].name, children[1].name
                    ),
                ));
            }
        };
        visited += 1;
        if visited > robot.joints.len() {
            return Err(UrdfError::joint(&j.name, "the joints form a loop"));
        }
        let child = link_of(&j.child.link).ok_or_else(|| {
            UrdfError::joint(
                &j.name,
                format!("refers to a missing link `{}`", j.child.link),
            )
        })?;
        let inertial = &child.inertial;
        let inertia_vals = [
            inertial.inertia.ixx,
            inertial.inertia.ixy,
            inertial.inertia.ixz,
            inertial.inertia.iyy,
            inertial.inertia.iyz,
            inertial.inertia.izz,
        ];
        if !finite(&inertia_vals)
            || !inertial.mass.value.is_finite()
            || !finite(&inertial.origin.xyz.0)
            || !finite(&inertial.origin.rpy.0)
        {
            return Err(UrdfError::link(&child.name, "non-finite <inertial> values"));
        }
        let locked = lock.iter().find(|(n, _)| *n == j.name).map(|(_, a)| *a);
        let joint_pose = pose(&j.origin);
        match (&j.joint_type, locked) {
            (urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous, None) => {
                let axis = Vector3::from(j.axis.xyz.0);
                let n = axis.norm();
                if n < 1e-9 {
                    return Err(UrdfError::joint(&j.name, "zero <axis>"));
                }
                if inertial.mass.value <= 0.0 {
                    return Err(UrdfError::link(
                        &child.name,
                        "a moving link needs an <inertial> with positive mass",
                    ));
                }
                let limits = match j.joint_type {
                    urdf_rs::JointType::Revolute => {
                        let (lo, hi) = (j.limit.lower, j.limit.upper);
                        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                            return Err(UrdfError::joint(&j.name, "<limit> needs lower < upper"));
                        }
                        Some((lo, hi))
                    }
                    _ => None,
                };
                let (damping, friction) = match &j.dynamics {
                    Some(d) => (d.damping, d.friction),
                    None => (0.0, 0.0),
                };
                if !(damping.is_finite()
                    && damping >= 0.0
                    && friction.is_finite()
                    && friction >= 0.0)
                {
                    return Err(UrdfError::joint(
                        &j.name,
                        "<dynamics> damping and friction must be finite and >= 0",
                    ));
                }
                let effort = if j.limit.effort > 0.0 {
                    j.limit.effort
                } else {
                    f64::INFINITY
                };
                let ipose = pose(&inertial.origin);
                let r = ipose.rotation.to_rotation_matrix();
                let i_local = Matrix3::new(
                    inertia_vals[0],
                    inertia_vals[1],
                    inertia_vals[2],
                    inertia_vals[1],
                    inertia_vals[3],
                    inertia_vals[4],
                    inertia_vals[2],
                    inertia_vals[4],
                    inertia_vals[5],
                );
                joints.push(ArmJoint {
                    name: j.name.clone(),
                    origin: offset * joint_pose,
                    axis: axis / n,
                    limits,
                    effort,
                    damping,
                    friction,
                    link: child.name.clone(),
                    mass: inertial.mass.value,
                    com: ipose.translation.vector,
                    inertia: r.matrix() * i_local * r.matrix().transpose(),
                    collisions: collision_shapes(child, &Isometry3::identity())?,
                });
                offset = Isometry3::identity();
            }
            (urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous, Some(angle))
            | (urdf_rs::JointType::Fixed, Some(angle)) => {
                let axis = Vector3::from(j.axis.xyz.0);
                let rot = if axis.norm() > 1e-9 {
                    UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle)
                } else {
                    UnitQuaternion::identity()
                };
                let child_pose = joint_pose * Isometry3::from_parts(Translation3::identity(), rot);
                merge_into_last(&mut joints, &j.name, child, &(offset * child_pose))?;
                if let Some(last) = joints.last_mut() {
                    last.collisions
                        .extend(collision_shapes(child, &(offset * child_pose))?);
                }
                offset *= child_pose;
            }
            (urdf_rs::JointType::Fixed, None) => {
                merge_into_last(&mut joints, &j.name, child, &(offset * joint_pose))?;
                if let Some(last) = joints.last_mut() {
                    last.collisions
                        .extend(collision_shapes(child, &(offset * joint_pose))?);
                }
                offset *= joint_pose;
            }
            (other, _) => {
                return Err(UrdfError::joint(
                    &j.name,
                    format!(
                        "unsupported joint type {other:?}: only revolute, continuous and fixed"
                    ),
                ));
            }
        }
        current = child.name.clone();
    }
    if joints.is_empty() {
        return Err(UrdfError::Element {
            kind: "robot",
            name: robot.name.clone(),
            message: "no actuated joint".into(),
        });
    }
    Ok(ArmDescription {
        name: robot.name.clone(),
        base: root.name.clone(),
        joints,
        end_effector: offset,
        end_effector_link: current,
    })
}

/// Adds the inertial of `child` (at pose `pose` in the last moving link's frame) to that
/// link: parallel-axis theorem. Fails for a massive link fixed to the base.
fn merge_into_last(
    joints: &mut [ArmJoint],
    joint_name: &str,
    child: &urdf_rs::Link,
    pose_in_last: &Isometry3<f64>,
) -> Result<(), UrdfError> {
    let m = child.inertial.mass.value;
    if m == 0.0 {
        return Ok(());
    }
    if m < 0.0 {
        return Err(UrdfError::link(&child.name, "negative mass"));
    }
    let Some(last) = joints.last_mut() else {
        return Err(UrdfError::joint(
            joint_name,
            "a massive link fixed to the base is not supported",
        ));
    };
    let i = &child.inertial;
    let ipose = pose_in_last * pose(&i.origin);
    let r = ipose.rotation.to_rotation_matrix();
    let il = Matrix3::new(
        i.inertia.ixx,
        i.inertia.ixy,
        i.inertia.ixz,
        i.inertia.ixy,
        i.inertia.iyy,
        i.inertia.iyz,
        i.inertia.ixz,
        i.inertia.iyz,
        i.inertia.izz,
    );
    let c_child = ipose.translation.vector;
    let m0 = last.mass;
    let total = m0 + m;
    let com = (last.com * m0 + c_child * m) / total;
    let shift = |i_c: Matrix3<f64>, mass: f64, d: Vector3<f64>| {
        i_c + (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * mass
    };
    last.inertia = shift(last.inertia, m0, last.com - com)
        + shift(r.matrix() * il * r.matrix().transpose(), m, c_child - com);
    last.mass = total;
    last.com = com;
    Ok(())
}

/// Reads and checks a URDF file.
pub fn load_arm(path: &std::path::Path, lock: &[(&str, f64)]) -> Result<ArmDescription, UrdfError> {
    let xml = std::fs::read_to_string(path).map_err(|e| UrdfError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    parse_arm(&xml, lock)
}
