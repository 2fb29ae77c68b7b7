//! Robot files: the documented, serde-based description of a robot, and the shipped
//! robots embedded in the crate.
//!
//! # Format (TOML; the same fields in JSON are accepted too)
//!
//! ```toml
//! format = 1                      # file format version
//! name = "puma560"
//! description = "free text"       # optional
//! convention = "standard_dh"      # A_i = Rz(q_i + offset) Tz(d) Tx(a) Rx(alpha)
//! gravity = [0.0, 0.0, -9.81]     # world frame, m/s^2
//! base = [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]   # optional 4x4, default identity
//! tool = [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]   # optional 4x4 in frame {n}
//!
//! [poses]                         # optional named configurations
//! qz = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
//!
//! [[links]]                       # one table per joint, base to tip
//! name = "j1"
//! joint = "revolute"              # or "prismatic"
//! a = 0.0                         # m
//! alpha = 1.5707963267948966      # rad
//! d = 0.0                         # m
//! offset = 0.0                    # rad
//! limits = [-2.79, 2.79]          # optional
//! velocity_limit = 3.14           # optional
//! mass = 0.0                      # kg
//! com = [0.0, 0.0, 0.0]           # m, in DH frame {i}
//! inertia = [[0.0, 0.0, 0.0], [0.0, 0.35, 0.0], [0.0, 0.0, 0.0]]  # about the COM
//! [links.drive]                   # optional; motor-side values, RTB conventions
//! gear_ratio = -62.6111
//! motor_inertia = 0.0002          # J_m
//! viscous = 0.00148               # B_m
//! coulomb = [0.395, -0.435]       # [Tc+, Tc-]
//! [links.motor]                   # optional DC motor (voltage control)
//! k_m = 0.065
//! k_b = 0.065
//! r_a = 1.2
//! v_max = 30.0
//! encoder_lines = 1000
//! ```
//!
//! Unknown fields are rejected, so a typo is reported with its name and line.
//!
//! The robot must be physical: every number finite and inside the documented bounds of
//! [`crate::limits`] (link masses at most `MAX_LINK_MASS` = 1e4 kg, inertias symmetric,
//! positive semi-definite and, for links with mass, satisfying the triangle inequality,
//! lengths at most `MAX_LENGTH`, gear ratios, friction and motor constants in range), at
//! most `MAX_DOF` links, and a file read from a path at most `MAX_ROBOT_FILE_BYTES`.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::dh::{DhLink, DhRobot};
use crate::drive::{DcMotor, Drive};
use crate::error::{DynamicsError, Result, invalid};
use crate::inertial::Inertial;
use crate::limits::{MAX_LENGTH, MAX_ROBOT_FILE_BYTES};
use crate::model::{JointKind, Model, check_dof};

/// Version of the robot file format this crate reads.
pub const FORMAT_VERSION: u32 = 1;

/// The robots shipped with the crate: `(name, TOML source)`.
pub const SHIPPED: &[(&str, &str)] = &[
    ("puma560", include_str!("../models/puma560.toml")),
    ("crs_a460", include_str!("../models/crs_a460.toml")),
];

/// The URDF of the PUMA 560 shipped with the crate (same rigid-body model as `puma560`).
pub const PUMA560_URDF: &str = include_str!("../models/puma560.urdf");

/// The URDFs shipped with the crate: `(name, URDF source)`. [`load`] and [`load_urdf`]
/// take these names where no file of that name exists.
pub const SHIPPED_URDF: &[(&str, &str)] = &[("puma560.urdf", PUMA560_URDF)];

/// A robot file as parsed (see the module documentation for the format).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// File format version, must equal [`FORMAT_VERSION`].
    pub format: u32,
    /// Robot name.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Kinematic convention; only `standard_dh`.
    pub convention: String,
    /// Gravity in the world frame.
    pub gravity: [f64; 3],
    /// Base pose (4x4 homogeneous, rows).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<[[f64; 4]; 4]>,
    /// Tool pose in frame `{n}` (4x4 homogeneous, rows).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool: Option<[[f64; 4]; 4]>,
    /// Named configurations.
    #[serde(default)]
    pub poses: BTreeMap<String, Vec<f64>>,
    /// The links, base to tip.
    pub links: Vec<LinkEntry>,
}

/// One `[[links]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkEntry {
    /// Joint name.
    pub name: String,
    /// `revolute` or `prismatic`.
    pub joint: JointKind,
    /// DH `a`.
    pub a: f64,
    /// DH `alpha`.
    pub alpha: f64,
    /// DH `d`.
    pub d: f64,
    /// DH joint offset.
    #[serde(default)]
    pub offset: f64,
    /// Position limits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<[f64; 2]>,
    /// Velocity limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_limit: Option<f64>,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in frame `{i}`.
    pub com: [f64; 3],
    /// Inertia about the COM, frame `{i}` axes (rows).
    pub inertia: [[f64; 3]; 3],
    /// Drive (motor side).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drive: Option<Drive>,
    /// DC motor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor: Option<DcMotor>,
}

fn pose_from_rows(field: &str, rows: &[[f64; 4]; 4]) -> Result<Isometry3<f64>> {
    let m = Matrix4::from_fn(|i, j| rows[i][j]);
    for i in 0..4 {
        for j in 0..4 {
            if !rows[i][j].is_finite() {
                return Err(invalid(
                    format!("{field}[{i}][{j}]"),
                    format!("must be finite, got {}", rows[i][j]),
                ));
            }
        }
    }
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    if (r.transpose() * r - Matrix3::identity()).abs().max() > 1e-9 || r.determinant() < 0.0 {
        return Err(invalid(field, "rotation part is not a proper rotation"));
    }
    if (m.fixed_view::<1, 4>(3, 0) - nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0))
        .abs()
        .max()
        > 1e-12
    {
        return Err(invalid(field, "last row must be [0, 0, 0, 1]"));
    }
    for axis in 0..3 {
        let v = m[(axis, 3)];
        if v.abs() > MAX_LENGTH {
            return Err(invalid(
                format!("{field}[{axis}][3]"),
                format!(
                    "translation must have magnitude <= {MAX_LENGTH:e} m (MAX_LENGTH), got {v:e}"
                ),
            ));
        }
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Isometry3::from_parts(
        Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        rot,
    ))
}

impl RobotFile {
    /// Parses TOML text. `source_name` is used in error messages.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| DynamicsError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })
    }

    /// Parses JSON text with the same schema.
    pub fn from_json_str(text: &str, source_name: &str) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| DynamicsError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })
    }

    /// Writes the file as TOML.
    pub fn to_toml_string(&self) -> String {
        // Serialising plain data of this shape cannot fail.
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// Validates the file and builds the model: the format and convention, at most
    /// [`crate::limits::MAX_DOF`] links (checked before anything per link is built), and
    /// every rule of a physical robot ([`crate::limits`]; see [`DhRobot::build`] and
    /// [`Model::from_spec`]).
    pub fn build(&self) -> Result<Model> {
        if self.format != FORMAT_VERSION {
            return Err(invalid(
                "format",
                format!(
                    "version {} is not supported (expected {FORMAT_VERSION})",
                    self.format
                ),
            ));
        }
        if self.convention != "standard_dh" {
            return Err(invalid(
                "convention",
                format!(
                    "`{}` is not supported (expected `standard_dh`)",
                    self.convention
                ),
            ));
        }
        if self.links.is_empty() {
            return Err(invalid(
                "links",
                "a robot file needs at least one [[links]] table",
            ));
        }
        check_dof("links", self.links.len())?;
        let base = match &self.base {
            Some(rows) => pose_from_rows("base", rows)?,
            None => Isometry3::identity(),
        };
        let tool = match &self.tool {
            Some(rows) => pose_from_rows("tool", rows)?,
            None => Isometry3::identity(),
        };
        let links = self
            .links
            .iter()
            .map(|l| DhLink {
                name: l.name.clone(),
                kind: l.joint,
                a: l.a,
                alpha: l.alpha,
                d: l.d,
                offset: l.offset,
                inertial: Inertial {
                    mass: l.mass,
                    com: Vector3::from(l.com),
                    inertia: Matrix3::from_fn(|i, j| l.inertia[i][j]),
                },
                limits: l.limits,
                velocity_limit: l.velocity_limit,
                drive: l.drive.unwrap_or_default(),
                motor: l.motor,
            })
            .collect();
        DhRobot {
            name: self.name.clone(),
            gravity: Vector3::from(self.gravity),
            base,
            tool,
            links,
            poses: self.poses.clone(),
        }
        .build()
    }
}

/// Names of the shipped robots.
pub fn shipped_names() -> Vec<&'static str> {
    SHIPPED.iter().map(|(n, _)| *n).collect()
}

/// Loads a shipped robot by name (`puma560`, `crs_a460`), embedded in the binary so it
/// works from any directory.
pub fn load_shipped(name: &str) -> Result<Model> {
    let (_, text) =
        SHIPPED
            .iter()
            .find(|(n, _)| *n == name)
            .ok_or_else(|| DynamicsError::UnknownRobot {
                name: name.to_string(),
                known: shipped_names().join(", "),
            })?;
    RobotFile::from_toml_str(text, &format!("<shipped {name}>"))?.build()
}

/// Loads a robot file from a path: `.toml` or `.json` robot files, or `.urdf` (the chain
/// to the last link of the single moving branch; see [`crate::urdf`] to name a tip).
pub fn load_path(path: &Path) -> Result<Model> {
    let shown = path.display().to_string();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let text = read_limited(path)?;
    match ext.as_str() {
        "toml" => RobotFile::from_toml_str(&text, &shown)?.build(),
        "json" => RobotFile::from_json_str(&text, &shown)?.build(),
        "urdf" | "xml" => crate::urdf::from_urdf_str(&text, None),
        _ => Err(DynamicsError::Parse {
            source_name: shown,
            message: "unknown extension (expected .toml, .json or .urdf)".to_string(),
        }),
    }
}

/// Reads a robot file as text, refusing one larger than [`MAX_ROBOT_FILE_BYTES`] before
/// reading it (and stopping the read at the bound, should the file grow meanwhile).
pub(crate) fn read_limited(path: &Path) -> Result<String> {
    use std::io::Read;
    let shown = || path.display().to_string();
    let io = |e: std::io::Error| DynamicsError::Io {
        path: shown(),
        message: e.to_string(),
    };
    let too_big = |bytes: u64| DynamicsError::Io {
        path: shown(),
        message: format!(
            "the file has {bytes} bytes; a robot file may have at most \
             {MAX_ROBOT_FILE_BYTES} (MAX_ROBOT_FILE_BYTES)"
        ),
    };
    let file = std::fs::File::open(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            DynamicsError::FileNotFound { path: shown() }
        } else {
            io(e)
        }
    })?;
    let len = file.metadata().map_err(io)?.len();
    if len > MAX_ROBOT_FILE_BYTES {
        return Err(too_big(len));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(MAX_ROBOT_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_ROBOT_FILE_BYTES {
        return Err(too_big(bytes.len() as u64));
    }
    String::from_utf8(bytes).map_err(|e| DynamicsError::Io {
        path: shown(),
        message: format!("not UTF-8 text: {e}"),
    })
}

/// Loads a robot by shipped name or by path: a shipped robot's name (`puma560`,
/// `crs_a460`) loads that; a shipped URDF's name (`puma560.urdf`) loads the shipped URDF
/// unless a file of that name exists; anything else is read as a file. A string that
/// looks like a path (it has an extension or a directory separator) but names no file is
/// [`DynamicsError::FileNotFound`]; any other unknown name is
/// [`DynamicsError::UnknownRobot`].
pub fn load(name_or_path: &str) -> Result<Model> {
    if SHIPPED.iter().any(|(n, _)| *n == name_or_path) {
        return load_shipped(name_or_path);
    }
    let path = Path::new(name_or_path);
    if !path.exists() {
        if let Some(text) = shipped_urdf(name_or_path) {
            return crate::urdf::from_urdf_str(text, None);
        }
        if path.extension().is_some() || name_or_path.contains(['/', '\\']) {
            return Err(DynamicsError::FileNotFound {
                path: name_or_path.to_string(),
            });
        }
        let urdfs: Vec<&str> = SHIPPED_URDF.iter().map(|(n, _)| *n).collect();
        return Err(DynamicsError::UnknownRobot {
            name: name_or_path.to_string(),
            known: format!(
                "{}, {} (or a path to a .toml/.json/.urdf file)",
                shipped_names().join(", "),
                urdfs.join(", ")
            ),
        });
    }
    load_path(path)
}

/// Loads a URDF by path, or a shipped URDF by name (`puma560.urdf`) where no file of that
/// name exists; `tip` names the end-effector link (see [`crate::urdf`]).
pub fn load_urdf(name_or_path: &str, tip: Option<&str>) -> Result<Model> {
    let path = Path::new(name_or_path);
    match shipped_urdf(name_or_path) {
        Some(text) if !path.exists() => crate::urdf::from_urdf_str(text, tip),
        _ => crate::urdf::from_urdf_file(path, tip),
    }
}

/// The source of the shipped URDF named `name`.
fn shipped_urdf(name: &str) -> Option<&'static str> {
    SHIPPED_URDF
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}
