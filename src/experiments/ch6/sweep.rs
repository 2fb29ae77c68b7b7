//! Chapter 6 as the base of a sweep: the CRS A460's controllers on one sampled plant,
//! learning from the first tick as in Tables 6.2-6.7.
//!
//! `PD`, `FF`, `CT` and the learners `LWPR RBD`, `LWPR GRAV`, `SOGP RBD`, `SOGP GRAV`
//! (initialised by the erroneous rigid-body model or its gravity vector, 6.3.2) follow
//! the slow figure-8 for `durations.cycles` cycles (`--quick`: divided by
//! `quick_divisor`), learning all along; the last cycle is the one measured.
//! Motor-babbling initialisations are not offered (their data would be babbled anew
//! for every sample).

use super::super::ch6_runs::{Ctl, Init, Learner, Phase as Ch6Phase, RunSpec as Ch6Spec};
use super::super::plan::{Phase, TASK};
use super::super::progress::Progress;
use super::super::sweep::base::{SweepBench, SweepRun};
use super::super::{ExperimentError, RunOptions};
use super::{bench, prepare};

/// The bench of a chapter-6 definition for a sweep sample (see the module doc).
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
    let (cfg, _) = prepare(text, &opts)?;
    let cycles = cfg.shorten(cfg.durations.cycles, quick);
    let b = bench(&cfg, Progress::default(), false)?;
    let mut phases = Vec::new();
    if cycles > 1 {
        phases.push(Phase::cycles(0, cycles - 1));
    }
    phases.push(Phase::cycles(0, 1).recording(TASK));
    let ctls = [
        ("PD", Ctl::Pd),
        ("FF", Ctl::Ff),
        ("CT", Ctl::Ct),
        ("LWPR RBD", Ctl::Learned(Learner::Lwpr, Init::Rbd)),
        ("LWPR GRAV", Ctl::Learned(Learner::Lwpr, Init::Gravity)),
        ("SOGP RBD", Ctl::Learned(Learner::Sogp, Init::Rbd)),
        ("SOGP GRAV", Ctl::Learned(Learner::Sogp, Init::Gravity)),
    ];
    let mut controllers = Vec::new();
    for (name, ctl) in ctls {
        let mut spec = b.plan(&Ch6Spec {
            label: name.into(),
            ctl,
            phases: vec![Ch6Phase {
                fast: false,
                cycles,
                payload: 0.0,
            }],
            paths: false,
            blend: false,
        })?;
        spec.phases = phases.clone();
        controllers.push(SweepRun {
            name: name.into(),
            spec,
            sampled_phase: 0,
        });
    }
    Ok(SweepBench {
        rig: b.rig(),
        sampled_plant: 0,
        controllers,
    })
}
