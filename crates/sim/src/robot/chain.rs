//! Reduced-coordinate rigid-body dynamics of a serial revolute chain, for the plant's own
//! fixed-step integrators (`PlantOptions::integrator`).
//!
//! From the checked URDF description (the same joint origins, axes, masses, COMs and
//! inertias that the rapier multibody is built from): forward kinematics, the joint-space
//! mass matrix `M(q) + diag(armature)` (kg m^2), the bias torques `h(q, qd) = C(q, qd) qd +
//! G(q)` (N m) by the recursive Newton-Euler algorithm with `qdd = 0` and the base
//! accelerated by `-gravity`, the Jacobian-transpose torques of a force at the end effector,
//! and `qdd = M^-1 (tau - h)` by a Cholesky factorisation. Everything is expressed in the
//! world (URDF base) frame. All buffers are allocated once, at construction: no step
//! allocates.

use nalgebra::{Isometry3, Matrix3, Vector3};

use super::urdf::ArmDescription;

/// One joint and the link it moves, in the form the recursions use.
#[derive(Debug, Clone)]
struct Joint {
    /// Rotation of the joint frame in the parent link's frame.
    origin_rot: Matrix3<f64>,
    /// Position of the joint frame in the parent link's frame (m).
    origin_pos: Vector3<f64>,
    /// Unit axis in the joint frame.
    axis: Vector3<f64>,
    /// Cross-product matrix of `axis` and its square (Rodrigues' formula).
    k: Matrix3<f64>,
    k2: Matrix3<f64>,
    /// Link mass (kg), COM in the link frame (m), inertia about the COM in the link frame.
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
    /// Reflected rotor inertia (kg m^2).
    armature: f64,
}

/// Per-link quantities at the current configuration (world frame).
#[derive(Debug, Clone, Copy, Default)]
struct Frame {
    /// Link orientation.
    rot: Matrix3<f64>,
    /// Joint origin (m).
    p: Vector3<f64>,
    /// Joint axis.
    z: Vector3<f64>,
    /// COM (m).
    c: Vector3<f64>,
    /// Inertia about the COM (kg m^2).
    iw: Matrix3<f64>,
}

/// A serial revolute chain with its workspace.
#[derive(Debug, Clone)]
pub(crate) struct Chain {
    joints: Vec<Joint>,
    end_effector_rot: Matrix3<f64>,
    end_effector_pos: Vector3<f64>,
    /// Gravity (m/s^2, world).
    gravity: Vector3<f64>,
    frames: Vec<Frame>,
    /// Mass matrix, then its Cholesky factor (row-major n x n, lower triangle used).
    m: Vec<f64>,
    /// RNEA workspace: each link's inertial force (N) and moment about its COM (N m).
    f: Vec<Vector3<f64>>,
    n: Vec<Vector3<f64>>,
}

impl Chain {
    /// The chain of `desc` with per-joint `armature` (empty: none) and `gravity` (m/s^2).
    pub(crate) fn new(desc: &ArmDescription, armature: &[f64], gravity: [f64; 3]) -> Self {
        let joints: Vec<Joint> = desc
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                let axis = j.axis.normalize();
                let k = axis.cross_matrix();
                Joint {
                    origin_rot: *j.origin.rotation.to_rotation_matrix().matrix(),
                    origin_pos: j.origin.translation.vector,
                    axis,
                    k,
                    k2: k * k,
                    mass: j.mass,
                    com: j.com,
                    inertia: j.inertia,
                    armature: armature.get(i).copied().unwrap_or(0.0),
                }
            })
            .collect();
        let n = joints.len();
        Self {
            joints,
            end_effector_rot: *desc.end_effector.rotation.to_rotation_matrix().matrix(),
            end_effector_pos: desc.end_effector.translation.vector,
            gravity: Vector3::from(gravity),
            frames: vec![Frame::default(); n],
            m: vec![0.0; n * n],
            f: vec![Vector3::zeros(); n],
            n: vec![Vector3::zeros(); n],
        }
    }

    /// Number of joints.
    pub(crate) fn ndofs(&self) -> usize {
        self.joints.len()
    }

    /// Forward kinematics at `q` (rad): every link's pose, axis, COM and world inertia.
    pub(crate) fn kinematics(&mut self, q: &[f64]) {
        let mut rot = Matrix3::identity();
        let mut pos = Vector3::zeros();
        for ((j, fr), &qi) in self.joints.iter().zip(self.frames.iter_mut()).zip(q) {
            // The joint frame in the world, then the rotation about its axis (Rodrigues).
            let p = pos + rot * j.origin_pos;
            let r_joint = rot * j.origin_rot;
            let (s, c) = qi.sin_cos();
            let r = r_joint * (Matrix3::identity() + j.k * s + j.k2 * (1.0 - c));
            fr.p = p;
            fr.z = r_joint * j.axis;
            fr.c = p + r * j.com;
            fr.iw = r * j.inertia * r.transpose();
            fr.rot = r;
            rot = r;
            pos = p;
        }
    }

    /// End-effector pose at the last `kinematics` configuration.
    pub(crate) fn end_effector(&self) -> (Matrix3<f64>, Vector3<f64>) {
        let last = self.frames.last().expect("at least one joint");
        (
            last.rot * self.end_effector_rot,
            last.p + last.rot * self.end_effector_pos,
        )
    }

    /// End-effector pose as an isometry.
    pub(crate) fn end_effector_pose(&self) -> Isometry3<f64> {
        let (r, p) = self.end_effector();
        Isometry3::from_parts(
            nalgebra::Translation3::from(p),
            nalgebra::UnitQuaternion::from_matrix(&r),
        )
    }

    /// Velocity (m/s) of the world point `x` fixed to the last link, at joint velocities `qd`.
    pub(crate) fn point_velocity(&self, x: &Vector3<f64>, qd: &[f64]) -> Vector3<f64> {
        self.frames
            .iter()
            .zip(qd)
            .fold(Vector3::zeros(), |v, (fr, &w)| {
                v + fr.z.cross(&(x - fr.p)) * w
            })
    }

    /// Adds the joint torques `J^T f` of the world force `f` (N) applied at the world point
    /// `x` (m) of the last link to `tau` (N m).
    pub(crate) fn add_point_force(&self, x: &Vector3<f64>, f: &Vector3<f64>, tau: &mut [f64]) {
        for (fr, t) in self.frames.iter().zip(tau) {
            *t += fr.z.dot(&(x - fr.p).cross(f));
        }
    }

    /// The mass matrix `M(q) + diag(armature)` at the last `kinematics` configuration into
    /// the internal buffer: `M_jk = sum_{i >= max(j, k)} m_i Jv_ij . Jv_ik + z_j . I_i z_k`.
    fn assemble_mass_matrix(&mut self) {
        let n = self.ndofs();
        for j in 0..n {
            for k in 0..=j {
                let mut s = 0.0;
                for i in j..n {
                    let fr = &self.frames[i];
                    let vj = self.frames[j].z.cross(&(fr.c - self.frames[j].p));
                    let vk = self.frames[k].z.cross(&(fr.c - self.frames[k].p));
                    s += self.joints[i].mass * vj.dot(&vk)
                        + self.frames[j].z.dot(&(fr.iw * self.frames[k].z));
                }
                if j == k {
                    s += self.joints[j].armature;
                }
                self.m[j * n + k] = s;
                self.m[k * n + j] = s;
            }
        }
    }

    /// The mass matrix (kg m^2, row-major) at `q`.
    pub(crate) fn mass_matrix(&mut self, q: &[f64]) -> &[f64] {
        self.kinematics(q);
        self.assemble_mass_matrix();
        &self.m
    }

    /// Bias torques `h = C(q, qd) qd + G(q)` (N m) at the last `kinematics` configuration:
    /// recursive Newton-Euler with `qdd = 0`, the base accelerated by `-gravity`.
    #[allow(clippy::needless_range_loop)] // the recursion indexes parallel per-link arrays
    fn bias(&mut self, qd: &[f64], h: &mut [f64]) {
        let n = self.ndofs();
        let (mut w_p, mut dw_p, mut a_p, mut p_p) = (
            Vector3::zeros(),
            Vector3::zeros(),
            -self.gravity,
            Vector3::zeros(),
        );
        for i in 0..n {
            let fr = &self.frames[i];
            let d = fr.p - p_p;
            // Acceleration of this joint's origin, a point of the parent link.
            let a = a_p + dw_p.cross(&d) + w_p.cross(&w_p.cross(&d));
            let wz = fr.z * qd[i];
            let w = w_p + wz;
            // The axis is fixed in the parent: d/dt (z qd) = w_parent x z qd (qdd = 0).
            let dw = dw_p + w_p.cross(&wz);
            let r = fr.c - fr.p;
            let ac = a + dw.cross(&r) + w.cross(&w.cross(&r));
            self.f[i] = ac * self.joints[i].mass;
            self.n[i] = fr.iw * dw + w.cross(&(fr.iw * w));
            (w_p, dw_p, a_p, p_p) = (w, dw, a, fr.p);
        }
        // Backward: force and moment (about the joint origin) that the parent exerts.
        let mut f_c = Vector3::zeros();
        let mut n_c = Vector3::zeros();
        let mut p_c = Vector3::zeros();
        for i in (0..n).rev() {
            let fr = &self.frames[i];
            let r = fr.c - fr.p;
            let f_i = self.f[i] + f_c;
            let n_i = self.n[i] + r.cross(&self.f[i]) + n_c + (p_c - fr.p).cross(&f_c);
            h[i] = fr.z.dot(&n_i);
            f_c = f_i;
            n_c = n_i;
            p_c = fr.p;
        }
    }

    /// Cholesky factorisation of the internal mass matrix in place (lower triangle).
    /// Returns false if it is not positive definite.
    fn factor(&mut self) -> bool {
        let n = self.ndofs();
        let m = &mut self.m;
        for j in 0..n {
            let mut d = m[j * n + j];
            for k in 0..j {
                d -= m[j * n + k] * m[j * n + k];
            }
            if !(d > 0.0 && d.is_finite()) {
                return false;
            }
            let d = d.sqrt();
            m[j * n + j] = d;
            for i in j + 1..n {
                let mut s = m[i * n + j];
                for k in 0..j {
                    s -= m[i * n + k] * m[j * n + k];
                }
                m[i * n + j] = s / d;
            }
        }
        true
    }

    /// Solves `L L^T x = b` in place with the factor of `factor`.
    fn solve(&self, b: &mut [f64]) {
        let n = self.ndofs();
        let m = &self.m;
        for i in 0..n {
            let mut s = b[i];
            for k in 0..i {
                s -= m[i * n + k] * b[k];
            }
            b[i] = s / m[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in i + 1..n {
                s -= m[k * n + i] * b[k];
            }
            b[i] = s / m[i * n + i];
        }
    }

    /// Forward dynamics: `qdd = M(q)^-1 (tau + J^T f - h(q, qd))` (rad/s^2) with the joint
    /// torques `tau` (N m) and the world force `f` (N) at the end effector. A mass matrix
    /// that is not positive definite gives `qdd = 0` and `false`.
    pub(crate) fn forward_dynamics(
        &mut self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        f_ext: &Vector3<f64>,
        qdd: &mut [f64],
    ) -> bool {
        self.kinematics(q);
        self.bias(qd, qdd);
        for (a, t) in qdd.iter_mut().zip(tau) {
            *a = t - *a;
        }
        if *f_ext != Vector3::zeros() {
            let (_, x) = self.end_effector();
            self.add_point_force(&x, f_ext, qdd);
        }
        self.assemble_mass_matrix();
        if self.factor() {
            self.solve(qdd);
            true
        } else {
            qdd.fill(0.0);
            false
        }
    }

    /// Column `i` of `M(q)^-1` at the last `kinematics` configuration into `out`.
    /// Returns false if the mass matrix is not positive definite.
    pub(crate) fn inverse_mass_column(&mut self, i: usize, out: &mut [f64]) -> bool {
        self.assemble_mass_matrix();
        if !self.factor() {
            return false;
        }
        out.fill(0.0);
        out[i] = 1.0;
        self.solve(out);
        true
    }

    /// Kinetic energy of the links and rotors at the last `kinematics` configuration and
    /// joint velocities `qd` (J): `sum m_i |v_ci|^2 / 2 + w_i . I_i w_i / 2 + armature qd^2 / 2`.
    pub(crate) fn kinetic_energy(&self, qd: &[f64]) -> f64 {
        let mut e = 0.0;
        let mut w = Vector3::zeros();
        for (i, (fr, j)) in self.frames.iter().zip(&self.joints).enumerate() {
            w += fr.z * qd[i];
            let v = self.frames[..=i]
                .iter()
                .zip(qd)
                .fold(Vector3::zeros(), |v, (fk, &wk)| {
                    v + fk.z.cross(&(fr.c - fk.p)) * wk
                });
            e += 0.5 * j.mass * v.dot(&v)
                + 0.5 * w.dot(&(fr.iw * w))
                + 0.5 * j.armature * qd[i] * qd[i];
        }
        e
    }

    /// Potential energy `-sum m_i g . c_i` at the last `kinematics` configuration (J).
    pub(crate) fn potential_energy(&self) -> f64 {
        self.frames
            .iter()
            .zip(&self.joints)
            .map(|(fr, j)| -j.mass * self.gravity.dot(&fr.c))
            .sum()
    }
}
