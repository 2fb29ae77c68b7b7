//! Documented bounds on everything a robot description may contain.
//!
//! A model is *physical* when every number in it is finite and inside these bounds; every
//! source of a model (a DH table built in code, a robot file in TOML or JSON, a URDF, a
//! serialised [`crate::ModelSpec`]) and every model edit (payloads, inertial scaling,
//! parameter estimates) is checked against them before anything is computed, and sizes
//! (joints, URDF links, file bytes) are checked before anything is allocated. The bounds
//! are generous for real manipulators (the largest industrial arms are far inside them)
//! and tight enough that no product the algorithms form (`m |c|^2`, `G^2 J_m`, `m g`, ...)
//! can overflow for bounded joint states; for inputs that are finite but so large that a
//! result still overflows (e.g. `qd = 1e200`), the checked entry points refuse the
//! non-finite result (see [`crate::DynamicsError::NonFiniteResult`]).
//!
//! # Mass and inertia
//!
//! * A link's mass is finite, `>= 0` and at most [`MAX_LINK_MASS`].
//! * A link's inertia about its centre of mass is symmetric, positive semi-definite, and
//!   its largest principal moment is at most [`MAX_LINK_INERTIA`].
//! * A link **with mass** (`m > 0`) must also satisfy the triangle inequality of its
//!   principal moments, `I_1 + I_2 >= I_3` for every ordering (a real mass distribution
//!   has `I_1 + I_2 - I_3 = 2 * integral of x_3^2 dm >= 0`), up to
//!   [`INERTIA_TRIANGLE_TOLERANCE`] times the trace.
//! * A **massless** link (`m = 0`) may carry rotational inertia that is not a mass
//!   distribution: the Robotics Toolbox's PUMA 560 (the thesis' reference model, shipped
//!   as `puma560` and in the reference URDF `tests/data/puma560_from_dh.urdf`) lumps the
//!   inertia of its joint-1 column on a massless link 1, `I = diag(0, 0.35, 0)`. Such an
//!   inertia must still be symmetric, positive semi-definite and bounded, and the link's
//!   first moment is zero; the triangle inequality is not applied to it.
//!
//! The tolerance: parameter sets identified on real arms are not exact. The PUMA 560's
//! link 3 (4.8 kg, `I = diag(0.066, 0.086, 0.0125)` as the Robotics Toolbox ships it,
//! after Corke and Armstrong-Helouvry 1994) has `0.066 + 0.0125 < 0.086`, short by 4.6 %
//! of its trace. [`INERTIA_TRIANGLE_TOLERANCE`] = 5 % of the trace accepts it and still refuses
//! tensors that are clearly not bodies (`diag(0.1, 0.1, 1)` is short by 67 %). The
//! tolerated set is a convex cone (`I_max <= (1 + tol) / 2 * trace(I)`), so rotating,
//! merging (parallel-axis theorem) and scaling valid bodies, which the URDF reader and
//! the model edits do, keeps them valid.
//!
//! # Geometry
//!
//! Every length a robot description states (DH `a` and `d`, each coordinate of a link's
//! centre of mass, of a robot file's base and tool translations, of a URDF joint or
//! inertial origin, of a payload's centre of mass) is finite with magnitude at most
//! [`MAX_LENGTH`]; every angle and rotation is finite and rotations are unit quaternions
//! (within `1e-6`). The chain form of a model ([`crate::ModelSpec`]: placements, link
//! frames, base, tool and body-frame centres of mass) holds positions *composed* from
//! such lengths (a DH body's centre of mass is its stated one moved by the row's
//! transform, a URDF placement the product of the fixed joints before it, a reduced
//! model's tool the locked joints' chain), so it is bounded by the looser
//! [`MAX_EXTENT`]. Gravity components are at most [`MAX_GRAVITY`].
//!
//! # Drives and motors
//!
//! Gear ratios are finite with `1 / MAX_GEAR_RATIO <= |G| <= MAX_GEAR_RATIO`. Motor
//! inertia, viscous friction and `Tc+` are finite and `>= 0`, `Tc-` finite and `<= 0`;
//! on the joint side the armature `G^2 J_m` is at most [`MAX_LINK_INERTIA`], the viscous
//! coefficient `G^2 B_m` at most [`MAX_JOINT_VISCOUS`] and the Coulomb levels `|G| |Tc|`
//! at most [`MAX_JOINT_TORQUE`]. DC-motor constants `k_m`, `k_b` are in
//! `(0, MAX_MOTOR_CONSTANT]`, the resistance `r_a` in
//! `[MIN_MOTOR_RESISTANCE, MAX_MOTOR_RESISTANCE]` and `v_max` in `(0, MAX_MOTOR_VOLTAGE]`.

/// Largest number of joints (degrees of freedom) of a model: 64.
///
/// Serial arms have 3 to 7 joints (the thesis' PUMA 560 and CRS A460 have 6) and
/// hyper-redundant research arms a few dozen. The workspace holds an `n x n` matrix and a
/// `6 x 10 n` block and the regressor a caller allocates is `n x 14 n`; at 64 joints these
/// are below 0.5 MB each, and the `O(n^2)` CRBA still fits a 1 kHz loop. Checked before
/// any per-joint buffer is allocated.
pub const MAX_DOF: usize = 64;

/// Largest number of links (and of joints) a URDF may contain: 1024.
///
/// A URDF describes a tree that may hold much more than the controlled chain (a humanoid
/// has about 60 links, a work cell with fixtures a few hundred); fixed and off-chain links
/// are merged into the chain's bodies. The tree search is quadratic in the link count, so
/// the bound also keeps a hostile file from hanging the loader. Checked before the tree
/// is built.
pub const MAX_URDF_LINKS: usize = 1024;

/// Largest robot file (TOML, JSON or URDF) read from a path: 16 MiB.
///
/// The shipped files are under 10 kB and a URDF of a large work cell (without meshes,
/// which are not read) well under 1 MB. Checked from the file's metadata before it is
/// read, and the read itself stops at the bound.
pub const MAX_ROBOT_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Largest mass of one link (kg): 1e4, ten tonnes.
///
/// The heaviest links of the largest serial industrial robots (2.3 t payload class)
/// weigh about a tonne; a factor ten leaves room for a last link carrying a payload and
/// for test rigs. With lengths bounded by [`MAX_LENGTH`] the first and second moments of
/// mass (`m c`, `m |c|^2`) stay below 1e10 and nothing the dynamics forms overflows for
/// bounded joint states. The reproducer of issue 14, a link of 1e308 kg, gave all-NaN
/// torques.
pub const MAX_LINK_MASS: f64 = 1e4;

/// Largest principal moment of inertia of one link about its centre of mass, and largest
/// joint-side armature `G^2 J_m` (kg m^2): 1e6.
///
/// A ten-tonne ([`MAX_LINK_MASS`]) slender link 30 m long has `m L^2 / 12 = 7.5e5`.
pub const MAX_LINK_INERTIA: f64 = 1e6;

/// Relative tolerance of the triangle inequality of principal moments: 0.05, so
/// `I_1 + I_2 >= I_3 - 0.05 (I_1 + I_2 + I_3)`. See the [module documentation](self) for
/// why 5 % (the PUMA 560's identified link 3 is short by 4.6 %).
pub const INERTIA_TRIANGLE_TOLERANCE: f64 = 0.05;

/// Largest magnitude of any length coordinate (m): 1e3.
///
/// The longest serial manipulators (space arms of 17 m, concrete-pump booms of about
/// 60 m) are far inside it, and the base may stand anywhere on a site-sized world frame.
pub const MAX_LENGTH: f64 = 1e3;

/// Largest magnitude of any position coordinate of a model's chain form (m): 1e6.
///
/// Positions of the chain form are composed of stated lengths (each at most
/// [`MAX_LENGTH`]) through a few transforms, so they may exceed `MAX_LENGTH`; this bound
/// leaves room for a thousand composed offsets and keeps `m |c|^2 <= 1e16`.
pub const MAX_EXTENT: f64 = 1e6;

/// Largest magnitude of a gravity component (m/s^2): 1e3, about 100 g (a centrifuge).
pub const MAX_GRAVITY: f64 = 1e3;

/// Largest gear ratio `|G|` (and `1 / MAX_GEAR_RATIO` the smallest): 1e4.
///
/// Harmonic drives reach 160:1 and multi-stage gearboxes about 1000:1. The bound keeps
/// `G^2 J_m` finite and the recovery of motor-side values `theta / G^2` (see
/// [`crate::Model::with_parameters`]) well conditioned.
pub const MAX_GEAR_RATIO: f64 = 1e4;

/// Largest joint-side viscous friction coefficient `G^2 B_m` (N m s/rad or N s/m): 1e6.
pub const MAX_JOINT_VISCOUS: f64 = 1e6;

/// Largest joint-side Coulomb friction level `|G| |Tc|` (N m or N): 1e6.
///
/// The largest robot joints deliver a few 1e4 N m.
pub const MAX_JOINT_TORQUE: f64 = 1e6;

/// Largest DC-motor torque constant `k_m` (N m/A) and back-EMF constant `k_b` (V s/rad):
/// 1e3 (industrial servo motors have 0.01 to 10).
pub const MAX_MOTOR_CONSTANT: f64 = 1e3;

/// Smallest armature resistance `r_a` (ohm): 1e-6. The motor model divides by it.
pub const MIN_MOTOR_RESISTANCE: f64 = 1e-6;

/// Largest armature resistance `r_a` (ohm): 1e6.
pub const MAX_MOTOR_RESISTANCE: f64 = 1e6;

/// Largest motor voltage limit `v_max` (V): 1e5.
pub const MAX_MOTOR_VOLTAGE: f64 = 1e5;

/// Largest number of inverse-kinematics iterations ([`crate::IkOptions::max_iterations`]):
/// 100 000. One iteration costs microseconds; the default is 200.
pub const MAX_IK_ITERATIONS: usize = 100_000;
