//! A multibody (reduced-coordinate) plant built from a checked URDF description.
//!
//! Inputs each step: joint torques (N m, clipped to the URDF effort limits) and an external
//! Cartesian force at the end effector (N, world frame: the human's force). Output: joint
//! positions and velocities, end-effector position and velocity. Fixed step (1 kHz default).
//! No colliders are created: collisions are off (the arms do not touch anything).
//!
//! Two ways to step it (`PlantOptions::integrator`): by default the plant's own
//! reduced-coordinate dynamics of the chain (`chain.rs`: Newton-Euler bias torques, the
//! joint-space mass matrix, a Cholesky solve; no allocation per step) with one RK4 (or
//! semi-implicit Euler) step; or rapier's physics pipeline on the rapier multibody that is
//! always built from the same description (and is the only path with collisions). The
//! tests hold the two to the same mass matrix (1e-9) and both to the analytic models.
//!
//! Joint friction is applied as a torque from the URDF `<dynamics>` values with the same
//! law as the analytic models (`b qd + fc tanh(qd / v_c)`, evaluated at the start of the
//! step and held over it); rapier's own default joint damping (0.1) is zeroed. Armature
//! (reflected rotor inertia, not a URDF element) is added to the mass matrix's diagonal
//! (rapier's per-DoF armature on its path). Joint limits: rapier's soft limit constraints
//! on its path; hard inelastic stops on the own path (the position clamped, the velocity
//! out of the range removed by a joint impulse through `M^-1`).

use nalgebra::{DMatrix, Isometry3, Vector3};
use rapier3d_f64::prelude::*;

use super::chain::Chain;
use super::urdf::ArmDescription;

/// How the plant advances its state over one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// rapier's physics pipeline: its multibody solver (`solver_iterations` substeps of a
    /// linearly implicit Euler step, each re-assembling the mass matrix) and its soft
    /// joint-limit constraints. Always used when `collisions` is on (contacts are rapier's).
    Rapier,
    /// The plant's own reduced-coordinate dynamics (Newton-Euler bias torques, the
    /// joint-space mass matrix, a Cholesky solve) with one semi-implicit Euler step
    /// (`qd += dt qdd`, then `q += dt qd`), as MuJoCo's Euler without implicit damping.
    Euler,
    /// The same dynamics with the classical fourth-order Runge-Kutta step (four
    /// evaluations; torques, friction and the end-effector force held over the step). The
    /// default: the unforced arm keeps its energy to < 1e-6 over 10 s at 1 kHz.
    #[default]
    Rk4,
}

/// Options of a rapier plant.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantOptions {
    /// Physics step (s); 1 ms by default.
    pub dt: f64,
    /// Gravity in the world (base) frame (m/s^2); URDF's z is up.
    pub gravity: [f64; 3],
    /// Armature per joint (kg m^2); empty means none.
    pub armature: Vec<f64>,
    /// Apply the URDF joint friction (viscous and Coulomb).
    pub friction: bool,
    /// Smoothing velocity of the Coulomb friction (rad/s).
    pub v_coulomb: f64,
    /// Enforce the URDF position limits (rapier joint limits).
    pub limits: bool,
    /// Create colliders from the URDF `<collision>` shapes (off by default: the arms then
    /// pass through everything, obstacles included).
    pub collisions: bool,
    /// Solver iterations of rapier (its substeps). rapier's default 4 keeps the unforced
    /// arm's energy within 0.3 % over 10 s; 2 gives 0.6 %, 1 gives 1.2 % at half the cost.
    pub solver_iterations: usize,
    /// The integrator (the own RK4 by default; rapier's pipeline whenever `collisions` is on).
    pub integrator: Integrator,
}

impl Default for PlantOptions {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            gravity: [0.0, 0.0, -9.81],
            armature: Vec::new(),
            friction: true,
            v_coulomb: 0.01,
            limits: true,
            collisions: false,
            solver_iterations: 4,
            integrator: Integrator::default(),
        }
    }
}

/// Why a plant could not be built or stepped.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantError {
    /// An option is out of range (its name).
    Option(&'static str, String),
    /// A vector had the wrong length.
    Dimension {
        /// What was passed.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
}

impl std::fmt::Display for PlantError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlantError::Option(name, m) => write!(f, "plant option `{name}`: {m}"),
            PlantError::Dimension {
                what,
                expected,
                got,
            } => write!(f, "`{what}` has {got} entries, expected {expected}"),
        }
    }
}

impl std::error::Error for PlantError {}

/// What one step did with its inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepFlags {
    /// A torque exceeded its effort limit and was clipped.
    pub saturated: bool,
    /// An input was NaN or infinite: zero torque and zero force were applied instead.
    pub non_finite_input: bool,
}

/// A rapier collider for a URDF shape (URDF cylinders and capsules lie along z, rapier's
/// cylinders along y and its `capsule_z` along z).
fn collider_of(
    shape: &super::urdf::CollisionShape,
    link: &str,
    pose: Pose,
) -> Result<ColliderBuilder, PlantError> {
    use super::urdf::CollisionShape as S;
    let y_to_z = Pose::from_rotation(Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2));
    Ok(match shape {
        S::Box(s) => ColliderBuilder::cuboid(s[0] / 2.0, s[1] / 2.0, s[2] / 2.0).position(pose),
        S::Sphere(r) => ColliderBuilder::ball(*r).position(pose),
        S::Capsule { radius, length } => {
            ColliderBuilder::capsule_z(length / 2.0, *radius).position(pose)
        }
        S::Cylinder { radius, length } => {
            ColliderBuilder::cylinder(length / 2.0, *radius).position(pose * y_to_z)
        }
        S::Mesh(file) => {
            return Err(PlantError::Option(
                "collisions",
                format!("link `{link}`: mesh collision geometry `{file}` is not supported"),
            ));
        }
    })
}

struct Link {
    body: RigidBodyHandle,
    parent: Option<RigidBodyHandle>,
    /// Joint axis in the parent link's frame.
    axis_in_parent: Vector3<f64>,
    damping: f64,
    friction: f64,
    effort: f64,
    mass: f64,
    com: Vector3<f64>,
    /// Inertia about the COM in the link frame.
    inertia: nalgebra::Matrix3<f64>,
    /// Position limits (rad) when `limits` is on.
    limits: Option<(f64, f64)>,
}

/// The state and buffers of the plant's own integrators (allocated once).
struct OwnDynamics {
    chain: Chain,
    integrator: Integrator,
    /// Joint velocities (rad/s).
    qd: Vec<f64>,
    /// Joint torques held over the step (N m): clipped input minus friction.
    tau: Vec<f64>,
    q0: Vec<f64>,
    qd0: Vec<f64>,
    qs: Vec<f64>,
    qds: Vec<f64>,
    acc: Vec<f64>,
    sum_q: Vec<f64>,
    sum_qd: Vec<f64>,
    col: Vec<f64>,
}

/// A serial arm: the own reduced-coordinate dynamics or rapier's multibody solver.
pub struct MultibodyArm {
    world: PhysicsWorld,
    root: RigidBodyHandle,
    joint0: MultibodyJointHandle,
    links: Vec<Link>,
    end_effector: Isometry3<f64>,
    options: PlantOptions,
    time: f64,
    f_ext: Vector3<f64>,
    flags: StepFlags,
    /// Joint positions, refreshed after every change of the configuration (rapier keeps
    /// them per link, not as one vector).
    q: Vec<f64>,
    /// The plant's own integrator, when it is not rapier's pipeline.
    own: Option<Box<OwnDynamics>>,
}

/// Joint friction torque `b qd + fc tanh(qd / v_c)` of link `l` at velocity `v` (N m).
fn friction_torque(l: &Link, options: &PlantOptions, v: f64) -> f64 {
    if options.friction {
        l.damping * v + l.friction * (v / options.v_coulomb).tanh()
    } else {
        0.0
    }
}

/// The arm's multibody, found by its first joint.
fn multibody_of(joints: &MultibodyJointSet, joint0: MultibodyJointHandle) -> &Multibody {
    joints
        .get(joint0)
        .map(|(mb, _)| mb)
        .expect("the arm's multibody exists while the arm does")
}

/// The generalized velocities of `mb` as a slice (rapier stores them contiguously).
fn velocities(mb: &Multibody) -> &[f64] {
    mb.generalized_velocity().data.into_slice()
}

fn to_vec(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

fn to_na(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        to_vec(&iso.translation.vector),
        Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

fn from_pose(p: &Pose) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        nalgebra::Translation3::new(p.translation.x, p.translation.y, p.translation.z),
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

impl MultibodyArm {
    /// Builds the plant at `q = 0`, at rest.
    pub fn new(desc: &ArmDescription, options: PlantOptions) -> Result<Self, PlantError> {
        let n = desc.ndofs();
        if !(options.dt.is_finite() && options.dt > 0.0 && options.dt <= 0.1) {
            return Err(PlantError::Option("dt", "must be in (0, 0.1] s".into()));
        }
        if !options.gravity.iter().all(|g| g.is_finite()) {
            return Err(PlantError::Option("gravity", "must be finite".into()));
        }
        if !(options.v_coulomb.is_finite() && options.v_coulomb > 0.0) {
            return Err(PlantError::Option("v_coulomb", "must be positive".into()));
        }
        if !options.armature.is_empty() && options.armature.len() != n {
            return Err(PlantError::Dimension {
                what: "armature",
                expected: n,
                got: options.armature.len(),
            });
        }
        if options
            .armature
            .iter()
            .any(|a| !(a.is_finite() && *a >= 0.0))
        {
            return Err(PlantError::Option(
                "armature",
                "must be finite and >= 0".into(),
            ));
        }
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(options.gravity[0], options.gravity[1], options.gravity[2]);
        world.integration_parameters.dt = options.dt;
        world.integration_parameters.num_solver_iterations = options.solver_iterations.max(1);

        let root = world.insert_body(RigidBodyBuilder::fixed());
        let mut parent = root;
        let mut parent_pose = Isometry3::<f64>::identity();
        let mut links = Vec::with_capacity(n);
        let mut joint0 = None;
        for (i, j) in desc.joints.iter().enumerate() {
            let pose = parent_pose * j.origin;
            let inertia = j.inertia;
            let mprops = MassProperties::with_inertia_matrix(
                to_vec(&j.com),
                j.mass,
                Matrix::from_cols_array(&[
                    inertia[(0, 0)],
                    inertia[(1, 0)],
                    inertia[(2, 0)],
                    inertia[(0, 1)],
                    inertia[(1, 1)],
                    inertia[(2, 1)],
                    inertia[(0, 2)],
                    inertia[(1, 2)],
                    inertia[(2, 2)],
                ]),
            );
            let body = world.insert_body(
                RigidBodyBuilder::dynamic()
                    .pose(to_pose(&pose))
                    .additional_mass_properties(mprops)
                    .can_sleep(false),
            );
            let basis = Pose::from_rotation(GenericJoint::complete_ang_frame(to_vec(&j.axis)));
            let mut builder = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .contacts_enabled(false)
                .local_frame1(to_pose(&j.origin) * basis)
                .local_frame2(basis);
            if options.limits
                && let Some((lo, hi)) = j.limits
            {
                builder = builder.limits(JointAxis::AngX, [lo, hi]);
            }
            let handle = world
                .insert_multibody_joint(parent, body, builder.build())
                .ok_or(PlantError::Option(
                    "joints",
                    "rapier refused a joint".into(),
                ))?;
            if i == 0 {
                joint0 = Some(handle);
            }
            links.push(Link {
                body,
                parent: if i == 0 { None } else { Some(parent) },
                axis_in_parent: j.origin.rotation * j.axis,
                damping: j.damping,
                friction: j.friction,
                effort: j.effort,
                mass: j.mass,
                com: j.com,
                inertia: j.inertia,
                limits: if options.limits { j.limits } else { None },
            });
            if options.collisions {
                for (pose_in_link, shape) in &j.collisions {
                    let collider = collider_of(shape, &j.link, to_pose(pose_in_link))?.density(0.0);
                    let PhysicsWorld {
                        bodies, colliders, ..
                    } = &mut world;
                    colliders.insert_with_parent(collider, body, bodies);
                }
            }
            parent = body;
            parent_pose = pose;
        }
        let joint0 = joint0.ok_or(PlantError::Option("joints", "no joint".into()))?;
        let own = match options.integrator {
            Integrator::Euler | Integrator::Rk4 if !options.collisions => {
                let mut chain = Chain::new(desc, &options.armature, options.gravity);
                chain.kinematics(&vec![0.0; n]);
                Some(Box::new(OwnDynamics {
                    chain,
                    integrator: options.integrator,
                    qd: vec![0.0; n],
                    tau: vec![0.0; n],
                    q0: vec![0.0; n],
                    qd0: vec![0.0; n],
                    qs: vec![0.0; n],
                    qds: vec![0.0; n],
                    acc: vec![0.0; n],
                    sum_q: vec![0.0; n],
                    sum_qd: vec![0.0; n],
                    col: vec![0.0; n],
                }))
            }
            _ => None,
        };
        let mut arm = Self {
            world,
            root,
            joint0,
            links,
            end_effector: desc.end_effector,
            options,
            time: 0.0,
            f_ext: Vector3::zeros(),
            flags: StepFlags::default(),
            q: vec![0.0; n],
            own,
        };
        {
            let armature = arm.options.armature.clone();
            let PhysicsWorld {
                bodies,
                colliders,
                multibody_joints,
                ..
            } = &mut arm.world;
            // rapier merges the additional mass properties at the first step; do it now so
            // that the mass matrix and force points are right before any step.
            for l in &arm.links {
                if let Some(rb) = bodies.get_mut(l.body) {
                    rb.recompute_mass_properties_from_colliders(colliders);
                }
            }
            let (mb, _) = multibody_joints
                .get_mut(arm.joint0)
                .expect("the arm's multibody exists");
            // Collapses the fixed root's free joint so that the DoFs are the arm's joints.
            mb.forward_kinematics(bodies, true);
            if mb.ndofs() != n {
                return Err(PlantError::Option(
                    "joints",
                    format!("rapier built {} DoFs for {n} joints", mb.ndofs()),
                ));
            }
            mb.damping_mut().fill(0.0);
            mb.update_rigid_bodies(bodies, true);
            if !armature.is_empty() {
                mb.armature_mut().copy_from_slice(&armature);
            }
        }
        arm.refresh_q();
        Ok(arm)
    }

    fn multibody(&self) -> &Multibody {
        multibody_of(&self.world.multibody_joints, self.joint0)
    }

    /// Adds a fixed box obstacle (half extents and centre in m, world frame). Needs
    /// `collisions` on: without it nothing would touch the obstacle.
    pub fn add_obstacle_box(
        &mut self,
        half_extents: [f64; 3],
        centre: [f64; 3],
    ) -> Result<(), PlantError> {
        if !self.options.collisions {
            return Err(PlantError::Option(
                "collisions",
                "an obstacle needs collisions on".into(),
            ));
        }
        if half_extents.iter().chain(&centre).any(|v| !v.is_finite())
            || half_extents.iter().any(|h| *h <= 0.0)
        {
            return Err(PlantError::Option(
                "obstacle",
                "finite centre and positive half extents".into(),
            ));
        }
        let body = self.world.insert_body(
            RigidBodyBuilder::fixed().translation(Vector::new(centre[0], centre[1], centre[2])),
        );
        let PhysicsWorld {
            bodies, colliders, ..
        } = &mut self.world;
        colliders.insert_with_parent(
            ColliderBuilder::cuboid(half_extents[0], half_extents[1], half_extents[2]),
            body,
            bodies,
        );
        Ok(())
    }

    /// Number of joints.
    pub fn ndofs(&self) -> usize {
        self.links.len()
    }

    /// Physics step (s).
    pub fn dt(&self) -> f64 {
        self.options.dt
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Joint positions (rad).
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Copies the joint positions out of rapier's links into `self.q` (no allocation).
    fn refresh_q(&mut self) {
        let mb = multibody_of(&self.world.multibody_joints, self.joint0);
        // Link 0 of the multibody is the fixed root; links 1.. are the joints in chain order.
        for (q, l) in self.q.iter_mut().zip(mb.links().skip(1)) {
            *q = l.joint().coords()[3];
        }
    }

    /// Joint velocities (rad/s).
    pub fn qd(&self) -> &[f64] {
        match &self.own {
            Some(o) => &o.qd,
            None => velocities(self.multibody()),
        }
    }

    /// The integrator that steps this plant (rapier's pipeline when collisions are on).
    pub fn integrator(&self) -> Integrator {
        self.own
            .as_ref()
            .map_or(Integrator::Rapier, |o| o.integrator)
    }

    /// Sets the joint state (positions in rad, velocities in rad/s).
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<(), PlantError> {
        let n = self.ndofs();
        for (what, v) in [("q", q), ("qd", qd)] {
            if v.len() != n {
                return Err(PlantError::Dimension {
                    what,
                    expected: n,
                    got: v.len(),
                });
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(PlantError::Option(what, "must be finite".into()));
            }
        }
        if let Some(o) = &mut self.own {
            self.q.copy_from_slice(q);
            o.qd.copy_from_slice(qd);
            o.chain.kinematics(q);
            return Ok(());
        }
        let disp: Vec<f64> = q.iter().zip(self.q()).map(|(a, b)| a - b).collect();
        let PhysicsWorld {
            bodies,
            multibody_joints,
            ..
        } = &mut self.world;
        let (mb, _) = multibody_joints
            .get_mut(self.joint0)
            .expect("the arm's multibody exists");
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().copy_from_slice(qd);
        mb.forward_kinematics(bodies, false);
        mb.update_rigid_bodies(bodies, true);
        // The bodies' velocities from the body Jacobians (rows: linear at the COM, angular),
        // so that energies and point velocities are right before the first step.
        let qd_vec = nalgebra::DVector::from_column_slice(qd);
        for link in mb.links() {
            let v = mb.body_jacobian(link.link_id()) * &qd_vec;
            if let Some(rb) = bodies.get_mut(link.rigid_body_handle())
                && !link.is_root()
            {
                rb.set_linvel(Vector::new(v[0], v[1], v[2]), false);
                rb.set_angvel(Vector::new(v[3], v[4], v[5]), false);
            }
        }
        self.refresh_q();
        Ok(())
    }

    /// Pose of the end-effector frame in the world.
    pub fn end_effector_pose(&self) -> Isometry3<f64> {
        if let Some(o) = &self.own {
            return o.chain.end_effector_pose();
        }
        let last = self.links.last().expect("at least one joint");
        from_pose(self.world.bodies[last.body].position()) * self.end_effector
    }

    /// End-effector position (m, world frame).
    pub fn x(&self) -> Vector3<f64> {
        if let Some(o) = &self.own {
            return o.chain.end_effector().1;
        }
        self.end_effector_pose().translation.vector
    }

    /// End-effector velocity (m/s, world frame).
    pub fn xd(&self) -> Vector3<f64> {
        if let Some(o) = &self.own {
            return o.chain.point_velocity(&o.chain.end_effector().1, &o.qd);
        }
        let last = self.links.last().expect("at least one joint");
        let p = self.x();
        to_na(self.world.bodies[last.body].velocity_at_point(to_vec(&p)))
    }

    /// The external force applied at the end effector during the last step (N, world).
    pub fn applied_force(&self) -> Vector3<f64> {
        self.f_ext
    }

    /// Flags of the last step.
    pub fn flags(&self) -> StepFlags {
        self.flags
    }

    /// Joint friction torques `b qd + fc tanh(qd / v_c)` at the current velocity (N m).
    pub fn friction_torques(&self) -> impl Iterator<Item = f64> + '_ {
        self.links
            .iter()
            .zip(self.qd())
            .map(|(l, &v)| friction_torque(l, &self.options, v))
    }

    /// One physics step with joint torques `tau` (N m) and the end-effector force `f_ext`
    /// (N, world frame). A non-finite input applies zero torque and force and sets the
    /// `non_finite_input` flag; torques beyond the effort limits are clipped (`saturated`).
    pub fn step(&mut self, tau: &[f64], f_ext: Vector3<f64>) -> Result<StepFlags, PlantError> {
        let n = self.ndofs();
        if tau.len() != n {
            return Err(PlantError::Dimension {
                what: "tau",
                expected: n,
                got: tau.len(),
            });
        }
        let mut flags = StepFlags::default();
        let finite = tau.iter().all(|t| t.is_finite()) && f_ext.iter().all(|f| f.is_finite());
        if !finite {
            flags.non_finite_input = true;
        }
        if self.own.is_some() {
            self.step_own(tau, f_ext, finite, &mut flags);
            self.time += self.options.dt;
            self.flags = flags;
            return Ok(flags);
        }
        let ee = self.x();
        let PhysicsWorld {
            bodies,
            multibody_joints,
            ..
        } = &mut self.world;
        // The friction at the start of the step, read from rapier's velocities in place.
        let qd = velocities(multibody_of(multibody_joints, self.joint0));
        for l in &self.links {
            if let Some(rb) = bodies.get_mut(l.body) {
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
        for (i, l) in self.links.iter().enumerate() {
            let mut t = if finite { tau[i] } else { 0.0 };
            if t.abs() > l.effort {
                t = t.signum() * l.effort;
                flags.saturated = true;
            }
            t -= friction_torque(l, &self.options, qd[i]);
            let parent_rot = match l.parent {
                Some(p) => from_pose(bodies[p].position()).rotation,
                None => from_pose(bodies[self.root].position()).rotation,
            };
            let axis_w = parent_rot * l.axis_in_parent;
            bodies[l.body].add_torque(to_vec(&(axis_w * t)), true);
            if let Some(p) = l.parent {
                bodies[p].add_torque(to_vec(&(-axis_w * t)), true);
            }
        }
        self.f_ext = if finite { f_ext } else { Vector3::zeros() };
        // The force at the end effector as a force at the last link's COM plus the torque
        // (p - c) x f about it.
        let last = self.links.last().expect("at least one joint");
        let pose = from_pose(bodies[last.body].position());
        let com_w = (pose * nalgebra::Point3::from(last.com)).coords;
        let torque = (ee - com_w).cross(&self.f_ext);
        let rb = &mut bodies[last.body];
        rb.add_force(to_vec(&self.f_ext), true);
        rb.add_torque(to_vec(&torque), true);
        self.world.step();
        self.refresh_q();
        self.time += self.options.dt;
        self.flags = flags;
        Ok(flags)
    }

    /// One step of the plant's own integrator (`self.own` is set): the torques clipped and
    /// the friction of the start of the step held, then Euler or RK4, then the limits.
    #[allow(clippy::needless_range_loop)] // RK4 indexes parallel per-joint buffers
    fn step_own(&mut self, tau: &[f64], f_ext: Vector3<f64>, finite: bool, flags: &mut StepFlags) {
        let o = self.own.as_deref_mut().expect("own dynamics");
        for (i, l) in self.links.iter().enumerate() {
            let mut t = if finite { tau[i] } else { 0.0 };
            if t.abs() > l.effort {
                t = t.signum() * l.effort;
                flags.saturated = true;
            }
            o.tau[i] = t - friction_torque(l, &self.options, o.qd[i]);
        }
        self.f_ext = if finite { f_ext } else { Vector3::zeros() };
        let f = self.f_ext;
        let dt = self.options.dt;
        let q = &mut self.q;
        match o.integrator {
            Integrator::Euler | Integrator::Rapier => {
                o.chain.forward_dynamics(q, &o.qd, &o.tau, &f, &mut o.acc);
                for ((q, v), a) in q.iter_mut().zip(o.qd.iter_mut()).zip(&o.acc) {
                    *v += dt * a;
                    *q += dt * *v;
                }
            }
            Integrator::Rk4 => {
                o.q0.copy_from_slice(q);
                o.qd0.copy_from_slice(&o.qd);
                o.qs.copy_from_slice(q);
                o.qds.copy_from_slice(&o.qd);
                // Stage k: acceleration at (qs, qds); weights 1, 2, 2, 1; next stage at
                // h/2, h/2, h from the start.
                for (stage, (w, c)) in [(1.0, 0.5), (2.0, 0.5), (2.0, 1.0), (1.0, 0.0)]
                    .into_iter()
                    .enumerate()
                {
                    o.chain
                        .forward_dynamics(&o.qs, &o.qds, &o.tau, &f, &mut o.acc);
                    for i in 0..o.qs.len() {
                        let (dq, dv) = (o.qds[i], o.acc[i]);
                        if stage == 0 {
                            o.sum_q[i] = w * dq;
                            o.sum_qd[i] = w * dv;
                        } else {
                            o.sum_q[i] += w * dq;
                            o.sum_qd[i] += w * dv;
                        }
                        o.qs[i] = o.q0[i] + c * dt * dq;
                        o.qds[i] = o.qd0[i] + c * dt * dv;
                    }
                }
                for i in 0..q.len() {
                    q[i] = o.q0[i] + dt / 6.0 * o.sum_q[i];
                    o.qd[i] = o.qd0[i] + dt / 6.0 * o.sum_qd[i];
                }
            }
        }
        o.chain.kinematics(q);
        // Joint limits as hard, inelastic stops: the position is clamped and a joint impulse
        // through M^-1 removes the velocity out of the range (the other joints respond).
        if self.links.iter().any(|l| l.limits.is_some()) {
            let mut any = false;
            for (qi, l) in q.iter_mut().zip(&self.links) {
                if let Some((lo, hi)) = l.limits
                    && (*qi < lo || *qi > hi)
                {
                    *qi = qi.max(lo).min(hi);
                    any = true;
                }
            }
            if any {
                o.chain.kinematics(q);
                for _ in 0..=self.links.len() {
                    let mut changed = false;
                    for (i, l) in self.links.iter().enumerate() {
                        let Some((lo, hi)) = l.limits else { continue };
                        let v = o.qd[i];
                        let out = (q[i] <= lo && v < 0.0) || (q[i] >= hi && v > 0.0);
                        if out && o.chain.inverse_mass_column(i, &mut o.col) && o.col[i] > 0.0 {
                            let lambda = -v / o.col[i];
                            for (qd, c) in o.qd.iter_mut().zip(&o.col) {
                                *qd += lambda * c;
                            }
                            o.qd[i] = 0.0;
                            changed = true;
                        }
                    }
                    if !changed {
                        break;
                    }
                }
            }
        }
    }

    /// The joint-space mass matrix at the current configuration: `M + armature` (no
    /// damping term). With rapier's pipeline, rapier's, from its multibody data; with the
    /// plant's own integrators, the one they use. Re-assembles the matrix; not for every step.
    pub fn mass_matrix(&mut self) -> DMatrix<f64> {
        let n = self.ndofs();
        if let Some(o) = &mut self.own {
            let m = DMatrix::from_row_slice(n, n, o.chain.mass_matrix(&self.q));
            o.chain.kinematics(&self.q);
            return m;
        }
        let PhysicsWorld {
            bodies,
            multibody_joints,
            ..
        } = &mut self.world;
        let (mb, _) = multibody_joints
            .get_mut(self.joint0)
            .expect("the arm's multibody exists");
        // Assembles M (dt = 0: no damping on the diagonal) and factorises it.
        let _ = mb.dof_inverse_inertia(bodies);
        let lu = mb.inv_augmented_mass();
        let mut inv = DMatrix::<f64>::zeros(n, n);
        for k in 0..n {
            let mut e = nalgebra::DVector::<f64>::zeros(n);
            e[k] = 1.0;
            if lu.solve_mut(&mut e) {
                inv.set_column(k, &e);
            } else {
                inv.fill(f64::NAN);
            }
        }
        inv.try_inverse()
            .unwrap_or_else(|| DMatrix::from_element(n, n, f64::NAN))
    }

    /// Kinetic energy of the links from rapier's body velocities (J).
    pub fn kinetic_energy(&self) -> f64 {
        if let Some(o) = &self.own {
            return o.chain.kinetic_energy(&o.qd);
        }
        let mut e = 0.0;
        for l in &self.links {
            let rb = &self.world.bodies[l.body];
            let v = to_na(rb.linvel());
            let w = to_na(rb.angvel());
            let rot = from_pose(rb.position()).rotation;
            // Inertia about the COM in the world frame from the body's local tensor.
            let r = rot.to_rotation_matrix();
            let iw = r.matrix() * l.inertia * r.matrix().transpose();
            e += 0.5 * l.mass * v.dot(&v) + 0.5 * w.dot(&(iw * w));
        }
        // Armature energy (per joint, qd_i^2 Ir_i / 2).
        if !self.options.armature.is_empty() {
            for (a, v) in self.options.armature.iter().zip(self.qd()) {
                e += 0.5 * a * v * v;
            }
        }
        e
    }

    /// Potential energy of the links in the gravity field (J), zero at COM height 0.
    pub fn potential_energy(&self) -> f64 {
        if let Some(o) = &self.own {
            return o.chain.potential_energy();
        }
        let g = Vector3::from(self.options.gravity);
        self.links
            .iter()
            .map(|l| {
                let pose = from_pose(self.world.bodies[l.body].position());
                -l.mass * g.dot(&(pose * nalgebra::Point3::from(l.com)).coords)
            })
            .sum()
    }
}
