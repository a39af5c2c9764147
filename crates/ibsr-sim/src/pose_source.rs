//! Where the robot thinks it is (docs/design.md §6.2): the task configuration's
//! `pose_source` — the true pose (the paper's setting), dead reckoning from noisy wheel
//! odometry, or Monte Carlo localisation in the scene's map — and the `Localiser` that
//! keeps the estimate of a task's episode.
//!
//! The learner's state, the heuristic `I(s')` and the shaped reward's distances are read from
//! the estimate; the simulator, the goal test, the metrics and the figures use the truth.
//!
//! ```
//! use ibsr_core::Env;
//! use ibsr_sim::{GridTask, GridTaskConfig, Scene, TaskConfig};
//! let config = GridTaskConfig::from_json(
//!     r#"{"pose_source": "odometry", "odometry": {"alpha": [0.1, 0.1, 0.1, 0.05]}}"#,
//! )?;
//! let mut task = GridTask::new(Scene::builtin("maze4x4")?, config)?;
//! task.reset(3)?;
//! for _ in 0..5 {
//!     task.step(0)?; // east
//! }
//! let errors = task.localisation_errors();
//! assert_eq!(errors.len(), 5); // one per step
//! assert!(errors.iter().all(|e| e.is_finite() && *e >= 0.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use ibsr_core::Rng;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::localisation::{Mcl, MclConfig};
use crate::odometry::{DeadReckoning, OdometryNoise};
use crate::pose::Pose;
use crate::robot::N_SONARS;
use crate::scene::Scene;
use crate::statics::SceneStatics;

/// The index of the localiser's random stream derived from an episode's seed (the sonar
/// noise keeps the seed's own stream, so a truth run draws exactly what it drew before).
const LOCALISER_STREAM: u64 = 0x10CA_1153;

/// Which pose the robot's learner sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseSource {
    /// The simulator's true pose (the paper's setting; no localisation error).
    #[default]
    Truth,
    /// Dead reckoning from the wheel odometry with the task's `odometry` noise: it drifts.
    Odometry,
    /// Monte Carlo localisation ([`Mcl`], configured by the task's `mcl`) from the noisy
    /// odometry and the 16 sonar readings the task senses, started around the known start.
    Mcl,
}

impl PoseSource {
    /// Whether this is [`PoseSource::Truth`].
    pub fn is_truth(self) -> bool {
        self == PoseSource::Truth
    }
}

/// What a task configuration says about localisation: the pose source, the wheel
/// odometry's noise, and the filter's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LocalisationConfig {
    pub source: PoseSource,
    pub odometry: OdometryNoise,
    pub mcl: MclConfig,
}

impl LocalisationConfig {
    /// The localisation part of a task configuration.
    pub fn of(source: PoseSource, odometry: OdometryNoise, mcl: MclConfig) -> Self {
        LocalisationConfig {
            source,
            odometry,
            mcl,
        }
    }

    /// The filter's configuration: `mcl`, its motion model the odometry's noise unless
    /// `mcl.motion` is set.
    pub fn filter(&self) -> MclConfig {
        MclConfig {
            motion: Some(self.mcl.motion.unwrap_or(self.odometry)),
            ..self.mcl
        }
    }

    /// Checks the odometry noise and the filter's parameters (the errors name `odometry.…`
    /// and `mcl.…`).
    pub fn validate(&self) -> Result<()> {
        self.odometry.check("odometry.alpha")?;
        self.mcl.validate().map_err(|e| prefix_field(e, "mcl."))
    }
}

/// `e` with its parameter name put under `prefix` (the filter's errors name its own fields).
fn prefix_field(e: crate::SimError, prefix: &str) -> crate::SimError {
    match e {
        crate::SimError::InvalidParameter {
            name,
            value,
            expected,
        } => crate::SimError::InvalidParameter {
            name: format!("{prefix}{name}"),
            value,
            expected,
        },
        other => other,
    }
}

/// The pose estimate of one task's episodes for a pose source other than the truth: dead
/// reckoning, and the filter when the source is MCL (its map, the scene's colliders, is
/// rasterised once per scene and shared by the tasks built in it: [`SceneStatics`]). Fed the true pose and the sensed readings after every step; it
/// records the localisation error (m, the distance from the estimated to the true position)
/// of every step since the last reset.
#[derive(Debug, Clone)]
pub(crate) struct Localiser {
    noise: OdometryNoise,
    odometry: DeadReckoning,
    mcl: Option<Box<Mcl>>,
    rng: Rng,
    estimate: Pose,
    errors: Vec<f64>,
}

impl Localiser {
    /// A localiser for `scene`, or `None` for [`PoseSource::Truth`]; its filter's map comes
    /// from `statics` (the scene's).
    pub fn new(
        scene: &Scene,
        config: &LocalisationConfig,
        statics: &SceneStatics,
    ) -> Result<Option<Self>> {
        config.validate()?;
        let start = scene.start_pose();
        let mut rng = Rng::new(0);
        let mcl = match config.source {
            PoseSource::Truth => return Ok(None),
            PoseSource::Odometry => None,
            PoseSource::Mcl => {
                let map = statics
                    .mcl_map(scene, &config.mcl)
                    .map_err(|e| prefix_field(e, "mcl."))?;
                Some(Box::new(
                    Mcl::with_map(map, config.filter(), Some(start), &mut rng)
                        .map_err(|e| prefix_field(e, "mcl."))?,
                ))
            }
        };
        Ok(Some(Localiser {
            noise: config.odometry,
            odometry: DeadReckoning::new(start, config.odometry),
            mcl,
            rng,
            estimate: start,
            errors: Vec::new(),
        }))
    }

    /// Starts an episode at the known true pose `start`, drawing from the stream of `seed`
    /// reserved for localisation.
    pub fn reset(&mut self, seed: u64, start: Pose) {
        self.rng = Rng::derive(seed, LOCALISER_STREAM);
        self.odometry = DeadReckoning::new(start, self.noise);
        self.estimate = match &mut self.mcl {
            Some(mcl) => {
                mcl.reset(Some(start), &mut self.rng);
                mcl.estimate()
            }
            None => start,
        };
        self.errors.clear();
    }

    /// Follows one step that took the robot to the true pose `truth`, after which it sensed
    /// `readings`: odometry integrates the step's motion with noise, and the filter (if any)
    /// predicts with that odometry and weighs the readings. Records the step's error.
    pub fn advance(&mut self, truth: Pose, readings: &[f64; N_SONARS]) {
        let before = self.odometry.estimate();
        let odometry = self.odometry.advance(truth, &mut self.rng);
        self.estimate = match &mut self.mcl {
            Some(mcl) => {
                mcl.predict(before, odometry, &mut self.rng);
                mcl.update(readings, &mut self.rng);
                mcl.estimate()
            }
            None => odometry,
        };
        self.errors
            .push((self.estimate.x - truth.x).hypot(self.estimate.y - truth.y));
    }

    /// The filter, for a pose source of MCL.
    pub fn mcl(&self) -> Option<&Mcl> {
        self.mcl.as_deref()
    }

    /// The current estimate of the pose.
    pub fn estimate(&self) -> Pose {
        self.estimate
    }

    /// The localisation error of every step since the last reset (m).
    pub fn errors(&self) -> &[f64] {
        &self.errors
    }
}
