//! Chapter 4 as the base of a sweep: the controllers of Tables 4.1-4.4 on one sampled
//! plant, each with its table's protocol.
//!
//! * `PD`, `FF`, `CT`: one settling cycle, then one evaluated cycle, on the sampled plant.
//! * `ACT`: adapts `durations.act` s on the sampled plant (viscous and Coulomb friction
//!   in its model if the plant has friction, none otherwise), then one evaluated cycle
//!   with adaptation off.
//! * `LWPR`: trains `durations.train`'s last milestone on the nominal plant (as the
//!   Simulation I model of Simulations II and III), then `durations.extra` s on the
//!   sampled plant, then one evaluated cycle with learning off.
//!
//! The trajectory is the table's: the figure-8 at the first `k_c` (Simulation IV: the
//! PE trajectory).

use invdyn_controller::AdaptiveFriction;

use super::super::plan::{ControllerSpec, Law, Phase, PlantChange, RunSpec};
use super::super::progress::Progress;
use super::super::sweep::base::{SweepBench, SweepRun};
use super::super::{ExperimentError, RunOptions};
use super::{evaluated, figure8, pe, prepare, settle_and_evaluate, setup};

/// The bench of a chapter-4 definition for a sweep sample (see the module doc).
pub(crate) fn sweep_bench(
    text: &str,
    quick: bool,
    seed: u64,
) -> Result<SweepBench, ExperimentError> {
    let opts = RunOptions {
        quick,
        seed,
        ..RunOptions::default()
    };
    let (cfg, nominal, scale, _) = prepare(text, &opts)?;
    let mut ch = setup(cfg, nominal, scale, seed, Progress::default(), false)?;
    let traj = if ch.cfg.table == "sim4" {
        pe(&ch)?
    } else {
        figure8(&ch, ch.cfg.trajectory.k_c[0])?.0
    };
    let lwpr = ch.lwpr(&traj)?;
    let plant = ch.plant_model(0.0, 0.0)?;
    // Plant 0: the nominal one (LWPR's pre-training); plant 1: the sample's.
    ch.with(vec![plant.clone(), plant], vec![traj]);
    let d = ch.cfg.durations.clone();
    let mut controllers: Vec<SweepRun> = [
        ("PD", Law::Pd),
        ("FF", Law::Feedforward),
        ("CT", Law::ComputedTorque),
    ]
    .into_iter()
    .map(|(name, law)| SweepRun {
        name: name.into(),
        spec: RunSpec::new(
            name,
            ControllerSpec::new(law),
            settle_and_evaluate(0).to_vec(),
        )
        .on_plant(1),
        sampled_phase: 0,
    })
    .collect();
    let friction = if ch.cfg.plant.friction {
        AdaptiveFriction::Full
    } else {
        AdaptiveFriction::None
    };
    controllers.push(SweepRun {
        name: "ACT".into(),
        spec: ch.act("ACT".into(), 1, friction),
        sampled_phase: 0,
    });
    let mut phases = Vec::new();
    if let Some(pre) = d.train.last().copied().filter(|t| *t > 0.0) {
        phases.push(Phase::seconds(0, pre));
    }
    let sampled_phase = phases.len();
    phases.push(
        Phase::seconds(0, d.extra)
            .plant(PlantChange::Swap(1))
            .restart(),
    );
    phases.push(evaluated(0));
    controllers.push(SweepRun {
        name: "LWPR".into(),
        spec: RunSpec::new("LWPR", lwpr, phases),
        sampled_phase,
    });
    Ok(SweepBench {
        rig: ch.rig,
        sampled_plant: 1,
        controllers,
    })
}
