//! The declarative plan of an experiment: runs made of phases.
//!
//! A [`RunSpec`] says which controller a run uses (its law, learner, prior,
//! initialisation, rates and fallback) and the [`Phase`]s it goes through: which
//! trajectory it follows and for how long (cycles or seconds), whether the plant is
//! swapped for another condition or reset, which payload it carries, whether the
//! controller learns, and what is measured. The chapters write their protocols as such
//! plans over a [`super::rig::Rig`] (the robot, its conditions, trajectories and shared
//! settings); [`super::runner`] carries them out the same way for every chapter and
//! gives a [`super::runner::RunRecord`] per run, which the chapter turns into its table.

use invdyn_controller::{AdaptiveFriction, Blend};
use invdyn_lwpr::LwprConfig;
use invdyn_sogp::GpConfig;

/// A prior model of the controllers (thesis 5.2.1), from the rig's model: what the
/// model-based controllers know.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Prior {
    /// The whole rigid-body model (with its motors and friction, where it has them).
    Rbd,
    /// Only its gravity vector (5.3).
    Gravity,
}

/// A learner and its settings.
#[derive(Debug, Clone, PartialEq)]
pub enum Learner {
    /// LWPR (chapter 3).
    Lwpr(LwprConfig),
    /// Sparse online GP (5.1.2).
    Sogp(GpConfig),
    /// Sparse pseudo-input GP (5.1.1).
    Spgp(GpConfig),
}

impl Learner {
    /// The learner's short name.
    pub fn name(&self) -> &'static str {
        match self {
            Learner::Lwpr(_) => "LWPR",
            Learner::Sogp(_) => "SOGP",
            Learner::Spgp(_) => "SPGP",
        }
    }
}

/// How a learner starts before its first run tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Init {
    /// Untrained (only its prior, if any).
    #[default]
    Fresh,
    /// Trained offline on the rig's motor-babbling data (6.3.2).
    Babbling,
    /// A GP's hyperparameters optimised offline on the rig's hyperparameter batch (5.3);
    /// other learners start fresh.
    Hyperparameters,
}

/// A learned feedforward controller: `u = K_p e + K_d e' + f(q_d, qd_d, qdd_d)`, with
/// `f` the learner (starting as `prior`, if any) trained online at `update_hz`.
#[derive(Debug, Clone, PartialEq)]
pub struct Learned {
    /// The learner.
    pub learner: Learner,
    /// The prior model the learner starts from (`None`: it starts from zero).
    pub prior: Option<Prior>,
    /// Offline initialisation.
    pub init: Init,
    /// Training samples per second.
    pub update_hz: f64,
    /// Rate of a GP's hyperparameter steps, Hz (`None`: one step every tick).
    pub background_hz: Option<f64>,
}

/// The control law of a run.
#[derive(Debug, Clone, PartialEq)]
pub enum Law {
    /// Independent-joint PD (2.30) with the rig's feedback gains.
    Pd,
    /// Feedforward with the rig's model (2.37-2.39), desired derivatives as given.
    Feedforward,
    /// Computed torque with the rig's model (2.41-2.42) and its acceleration gains.
    ComputedTorque,
    /// Adaptive computed torque (3.2) on the rig's model, with this friction model.
    Adaptive(AdaptiveFriction),
    /// Learned feedforward.
    Learned(Box<Learned>),
}

/// The controller of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSpec {
    /// The law.
    pub law: Law,
    /// The model that replaces an unusable model output (and that a blend mixes with).
    pub fallback: Option<Prior>,
    /// The confidence blend of the learner with the fallback from the first tick.
    pub blend: Option<Blend>,
}

impl ControllerSpec {
    /// A controller with this law, no fallback and no blend.
    pub fn new(law: Law) -> Self {
        Self {
            law,
            fallback: None,
            blend: None,
        }
    }

    /// The same with a fallback model.
    pub fn with_fallback(mut self, fallback: Option<Prior>) -> Self {
        self.fallback = fallback;
        self
    }
}

/// How long a phase lasts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Length {
    /// Whole cycles of the phase's trajectory.
    Cycles(usize),
    /// Seconds of simulated time, divided by the `--quick` divisor (at least one tick).
    Seconds(f64),
    /// So many ticks, exactly.
    Ticks(usize),
}

/// Where a phase starts on its trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Start {
    /// Where the run is: the trajectory's clock goes on (a new trajectory starts at its
    /// first sample).
    #[default]
    Continue,
    /// At the trajectory's first sample (its clock restarts; the plant is not moved).
    Restart,
}

/// What happens to the plant when a phase starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlantChange {
    /// Nothing.
    #[default]
    Keep,
    /// Its state is reset to the trajectory's sample at the phase's start.
    Reset,
    /// A fresh plant of condition `c` (and fresh sensors), in the state of the
    /// trajectory's sample at the phase's start; the controller is kept.
    Swap(usize),
}

/// What a phase measures (per-cycle joint errors are always kept).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Record {
    /// RMS tool position and orientation error over the phase (chapter 4), with a
    /// trace of the joints and tool path.
    pub task: bool,
    /// Per-joint RMS joint error over the phase (chapter 5), with a joint trace.
    pub joints: bool,
    /// The share of the needed torque along the desired path that the controller's
    /// model output supplies (thesis 4.3).
    pub share: bool,
    /// The training samples a learner would see, one per tick: `[q, qd, qdd]` as
    /// measured, with the acceleration the rig's controllers train on (measured or
    /// desired), and the applied command (e.g. motor babbling, 6.3.2).
    pub samples: bool,
}

/// One stretch of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Phase {
    /// Index of the trajectory in the rig.
    pub trajectory: usize,
    /// How long.
    pub length: Length,
    /// Where it starts on the trajectory.
    pub start: Start,
    /// What happens to the plant first.
    pub plant: PlantChange,
    /// Payload at the rig's payload site, kg (`Some(0)`: none; `None`: unchanged).
    pub payload: Option<f64>,
    /// Whether the controller learns (or adapts).
    pub learn: bool,
    /// Turn the confidence blend on (`Some(Some(_))`) or off (`Some(None)`).
    pub blend: Option<Option<Blend>>,
    /// What is measured.
    pub record: Record,
}

impl Phase {
    /// `cycles` of trajectory `trajectory`, learning, nothing else changed.
    pub fn cycles(trajectory: usize, cycles: usize) -> Self {
        Self {
            trajectory,
            length: Length::Cycles(cycles),
            start: Start::Continue,
            plant: PlantChange::Keep,
            payload: None,
            learn: true,
            blend: None,
            record: Record::default(),
        }
    }

    /// `seconds` of trajectory `trajectory`, learning.
    pub fn seconds(trajectory: usize, seconds: f64) -> Self {
        Self {
            length: Length::Seconds(seconds),
            ..Self::cycles(trajectory, 0)
        }
    }

    /// `ticks` ticks of trajectory `trajectory`, learning.
    pub fn ticks(trajectory: usize, ticks: usize) -> Self {
        Self {
            length: Length::Ticks(ticks),
            ..Self::cycles(trajectory, 0)
        }
    }

    /// The same, learning or not.
    pub fn learning(mut self, learn: bool) -> Self {
        self.learn = learn;
        self
    }

    /// The same, measuring `record`.
    pub fn recording(mut self, record: Record) -> Self {
        self.record = record;
        self
    }

    /// The same, starting at the trajectory's first sample.
    pub fn restart(mut self) -> Self {
        self.start = Start::Restart;
        self
    }

    /// The same, with this plant change first.
    pub fn plant(mut self, change: PlantChange) -> Self {
        self.plant = change;
        self
    }

    /// The same, with this payload (kg, 0: none).
    pub fn payload(mut self, kg: f64) -> Self {
        self.payload = Some(kg);
        self
    }

    /// The same, blending (or not) from its start.
    pub fn blend(mut self, blend: Option<Blend>) -> Self {
        self.blend = Some(blend);
        self
    }
}

/// Task errors and a trace.
pub const TASK: Record = Record {
    task: true,
    joints: false,
    share: false,
    samples: false,
};

/// Joint errors and a trace.
pub const JOINTS: Record = Record {
    task: false,
    joints: true,
    share: false,
    samples: false,
};

/// A run to make.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Name (row label stem, signal label, log segment).
    pub label: String,
    /// The plant condition the run starts on (index into the rig's plants).
    pub plant: usize,
    /// Controller.
    pub controller: ControllerSpec,
    /// Phases, in order.
    pub phases: Vec<Phase>,
    /// Record the tool path of the first and last cycle (phases of whole cycles only).
    pub paths: bool,
}

impl RunSpec {
    /// A run of `controller` on plant condition 0 through `phases`.
    pub fn new(label: impl Into<String>, controller: ControllerSpec, phases: Vec<Phase>) -> Self {
        Self {
            label: label.into(),
            plant: 0,
            controller,
            phases,
            paths: false,
        }
    }

    /// The same, starting on plant condition `c`.
    pub fn on_plant(mut self, c: usize) -> Self {
        self.plant = c;
        self
    }
}
