//! Monte Carlo localisation (Thrun, Burgard & Fox, *Probabilistic Robotics*, ch. 8.3;
//! augmented MCL, table 8.3) with the sonar ring and a likelihood field.

use std::sync::Arc;

use ibsr_core::Rng;

use crate::error::{Result, SimError, check_non_negative, check_positive};
use crate::localisation::{DistanceField, LikelihoodField};
use crate::odometry::{OdometryIncrement, OdometryNoise};
use crate::pose::{Pose, wrap_angle};
use crate::robot::{N_SONARS, SONAR_APERTURE, SONAR_MOUNTS, SONAR_RANGE};
use crate::scene::Obstacle;

/// The most particles an [`Mcl`] may have.
pub const MAX_PARTICLES: usize = 1 << 22;

/// The most arc points per beam ([`MclConfig::arc_points`]).
pub const MAX_ARC_POINTS: usize = 9;

/// The ranges at which a reading at the sonar's range is checked against the map
/// ([`MclConfig::free_space`]): the arcs at a quarter, half, three quarters and all of the
/// range, 0.25 m apart (2.5 σ_hit with the default).
pub const FREE_SPACE_RANGES: usize = 4;

/// The largest [`MclConfig::free_space`]: a silent cone beside a wall keeps 1 % of a
/// particle's weight, so that one reading never zeroes every particle.
pub const MAX_FREE_SPACE: f64 = 0.99;

/// The parameters of [`Mcl`] (serde: unknown keys are rejected, missing keys take the
/// defaults below).
///
/// ```
/// use ibsr_sim::localisation::MclConfig;
/// let config: MclConfig = serde_json::from_str(r#"{"particles": 1000, "sigma_hit": 0.15}"#)?;
/// assert_eq!(config.particles, 1000);
/// assert_eq!(config.z_hit, MclConfig::default().z_hit);
/// assert!(serde_json::from_str::<MclConfig>(r#"{"particle": 10}"#).is_err());
/// let bad = MclConfig { sigma_hit: 0.0, ..MclConfig::default() };
/// assert!(bad.validate().unwrap_err().to_string().contains("sigma_hit"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MclConfig {
    /// Number of particles (default 500; 1 ..= [`MAX_PARTICLES`]).
    pub particles: usize,
    /// The motion model's noise, applied per particle in [`Mcl::predict`]. `None` (the
    /// default): in a task, the task's own odometry noise (`odometry.alpha`: the filter knows
    /// its robot's odometry model, as a calibrated one would); for a filter built on its own,
    /// [`DEFAULT_MOTION`]. A motion model much wider than the odometry's noise spreads the
    /// particles faster than the robot drifts: in the tasks' sparse scenes, where the 1 m
    /// sonar often sees nothing, that made the estimate worse than dead reckoning
    /// (docs/design.md §6.2).
    pub motion: Option<OdometryNoise>,
    /// Weight of the Gaussian "hit" part of the sensor model (default 0.8; in [0, 1]).
    pub z_hit: f64,
    /// Weight of the uniform "random reading" part (default 0.2; in [0, 1]; `z_hit + z_rand`
    /// > 0). It bounds how much one wrong reading can cost a particle.
    pub z_rand: f64,
    /// Standard deviation of a beam endpoint's distance to the nearest obstacle (m, default
    /// 0.1): range noise, and the gaps between a beam's arc points (0.13·r apart at most with
    /// the default 3).
    pub sigma_hit: f64,
    /// Points per beam on the arc of radius r across the cone (default 3: both edges and the
    /// axis; 1 = the axis only; 1 ..= 9). A sonar reports the nearest echo anywhere in its
    /// cone, so the arc touches an obstacle somewhere: a beam's likelihood is that of its arc
    /// point nearest to an obstacle. The axis alone biases the estimate by about 0.1 m where
    /// walls are seen at a slant.
    pub arc_points: usize,
    /// Cell side of the distance field (m, default 0.025; at most half the thinnest wall).
    pub resolution: f64,
    /// Distance cap of the distance field (m, default 0.5: 5 σ_hit, beyond which only
    /// `z_rand` is left of the likelihood).
    pub max_distance: f64,
    /// The weight of a reading at the sonar's range, `f` (default 0: such a reading carries
    /// no information, the likelihood field's rule; in [0, 0.99]). A reading at the range
    /// says that the cone held no echoing obstacle: with `f` > 0 it weighs each particle by
    /// `1 − f·q`, `q` = `exp(−d²/2σ_hit²)` at the cone's sample point nearest an obstacle
    /// (its arc points at [`FREE_SPACE_RANGES`] ranges up to the sonar's), so that a particle
    /// whose map puts a wall in a silent cone loses weight. `f` is the chance that an
    /// obstacle in the cone echoes (1 − the rate of specular misses and dropouts). Off by
    /// default: it costs a second weighing, and it changes the filter measured in
    /// docs/design.md §6.2. The model takes a silent reading as exact: the outermost arc lies
    /// at the range itself, so an obstacle just beyond it (within about 2 σ_hit) still costs
    /// a particle some weight, and with sonar range noise (`noise.range_std`) readings near
    /// the range are clamped to it and read as silent. Left out of a configuration written
    /// out while 0, so that configurations (and the run stores that hash them) written before
    /// it existed are unchanged.
    #[serde(skip_serializing_if = "is_zero")]
    pub free_space: f64,
    /// Rate of the slow average of the measurement likelihood (default 0.001; in (0, 1)).
    pub alpha_slow: f64,
    /// Rate of the fast average (default 0.2; in (alpha_slow, 1]; with the 0.1 often
    /// quoted, injection went on for longer after the filter had found the truth again in
    /// the maze's kidnapping test). When the fast average falls below the slow one, a
    /// fraction `1 − w_fast/w_slow` of the resampled particles are drawn at random from the
    /// free space instead (recovery from a kidnapping).
    pub alpha_fast: f64,
    /// Resample when the effective sample size `1/Σw²` is at most this fraction of the
    /// particles (default 0.5; in [0, 1]; 1 resamples after every update with readings).
    pub resample_threshold: f64,
    /// The free space that global initialisation and random particles sample from: points of
    /// the area at least this far from every obstacle (m, default 0.2, about the robot's
    /// half width).
    pub free_clearance: f64,
    /// Standard deviation of the initial particles' x and y around a known start (m, default
    /// 0.05).
    pub initial_std_xy: f64,
    /// Standard deviation of the initial particles' heading around a known start (rad,
    /// default 0.05).
    pub initial_std_theta: f64,
}

/// The motion model of a filter built on its own whose configuration leaves
/// [`MclConfig::motion`] unset: α = `[0.05, 0.05, 0.05, 0.02]`, a wide model for odometry
/// of unknown quality.
pub const DEFAULT_MOTION: OdometryNoise = OdometryNoise {
    alpha: [0.05, 0.05, 0.05, 0.02],
};

impl Default for MclConfig {
    fn default() -> Self {
        MclConfig {
            particles: 500,
            motion: None,
            z_hit: 0.8,
            z_rand: 0.2,
            sigma_hit: 0.1,
            arc_points: 3,
            free_space: 0.0,
            resolution: 0.025,
            max_distance: 0.5,
            alpha_slow: 0.001,
            alpha_fast: 0.2,
            resample_threshold: 0.5,
            free_clearance: 0.2,
            initial_std_xy: 0.05,
            initial_std_theta: 0.05,
        }
    }
}

/// Whether an option that is off at 0 is off (serde: such a field is not written out).
fn is_zero(value: &f64) -> bool {
    *value == 0.0
}

/// Checks that `value` is a finite number in `[0, 1]`.
fn check_unit(name: &str, value: f64) -> Result<f64> {
    if value.is_finite() && (0.0..=1.0).contains(&value) {
        Ok(value)
    } else {
        Err(SimError::invalid(name, value, "must be a number in [0, 1]"))
    }
}

impl MclConfig {
    /// Checks every parameter; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_PARTICLES).contains(&self.particles) {
            return Err(SimError::invalid(
                "particles",
                self.particles,
                format!("must be in 1..={MAX_PARTICLES}"),
            ));
        }
        if let Some(motion) = &self.motion {
            motion.check("motion.alpha")?;
        }
        check_unit("z_hit", self.z_hit)?;
        check_unit("z_rand", self.z_rand)?;
        if self.z_hit + self.z_rand <= 0.0 {
            return Err(SimError::invalid(
                "z_rand",
                self.z_rand,
                "z_hit + z_rand must be > 0",
            ));
        }
        if !(self.sigma_hit.is_finite()
            && (1e-3..=crate::error::MAX_PARAMETER).contains(&self.sigma_hit))
        {
            return Err(SimError::invalid(
                "sigma_hit",
                self.sigma_hit,
                format!(
                    "must be a finite number in [0.001, {}] m",
                    crate::error::MAX_PARAMETER
                ),
            ));
        }
        if !(1..=MAX_ARC_POINTS).contains(&self.arc_points) {
            return Err(SimError::invalid(
                "arc_points",
                self.arc_points,
                format!("must be in 1..={MAX_ARC_POINTS}"),
            ));
        }
        if !(self.free_space.is_finite() && (0.0..=MAX_FREE_SPACE).contains(&self.free_space)) {
            return Err(SimError::invalid(
                "free_space",
                self.free_space,
                format!("must be a number in [0, {MAX_FREE_SPACE}]"),
            ));
        }
        check_positive("resolution", self.resolution)?;
        check_positive("max_distance", self.max_distance)?;
        let alpha_slow = check_unit("alpha_slow", self.alpha_slow)?;
        if !(alpha_slow > 0.0 && alpha_slow < 1.0) {
            return Err(SimError::invalid(
                "alpha_slow",
                alpha_slow,
                "must be in (0, 1)",
            ));
        }
        let alpha_fast = check_unit("alpha_fast", self.alpha_fast)?;
        if alpha_fast <= alpha_slow {
            return Err(SimError::invalid(
                "alpha_fast",
                alpha_fast,
                format!("must be in (alpha_slow = {alpha_slow}, 1]"),
            ));
        }
        check_unit("resample_threshold", self.resample_threshold)?;
        check_non_negative("free_clearance", self.free_clearance)?;
        check_non_negative("initial_std_xy", self.initial_std_xy)?;
        check_non_negative("initial_std_theta", self.initial_std_theta)?;
        Ok(())
    }
}

/// How spread out the particles are about their weighted mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Weighted root-mean-square distance of the positions from the mean position (m).
    pub position: f64,
    /// Circular standard deviation of the headings, `√(−2 ln R)` with `R` the length of the
    /// weighted mean unit heading vector (rad; ∞ for headings that cancel out).
    pub heading: f64,
}

/// The part of an [`Mcl`] that depends on the map and not on the particles: the sensor
/// model's [`LikelihoodField`] over the map's [`DistanceField`], and the free cells that
/// random particles are drawn from. It is built once per map and configuration
/// ([`MclMap::new`]) and shared, read-only, by every filter of that map
/// ([`Mcl::with_map`]): the tasks of an experiment's runs in one scene then rasterise it once
/// (docs/design.md §8), and each filter is still the one [`Mcl::new`] would build.
///
/// ```
/// use std::sync::Arc;
/// use ibsr_core::Rng;
/// use ibsr_sim::{localisation::{Mcl, MclConfig, MclMap}, Scene};
/// let scene = Scene::builtin("maze4x4")?;
/// let config = MclConfig::default();
/// let map = Arc::new(MclMap::new(&scene.colliders(), scene.width(), scene.height(), &config)?);
/// let start = Some(scene.start_pose());
/// let a = Mcl::with_map(Arc::clone(&map), config, start, &mut Rng::new(1))?;
/// let b = Mcl::new(&scene.colliders(), scene.width(), scene.height(), config, start, &mut Rng::new(1))?;
/// assert!(std::ptr::eq(a.likelihood_field(), map.likelihood_field())); // shared, not copied
/// assert_eq!(a.particles(), b.particles()); // and the same filter as a fresh one
/// // A configuration whose map parameters differ cannot use it.
/// let finer = MclConfig { resolution: 0.02, ..config };
/// assert!(Mcl::with_map(map, finer, start, &mut Rng::new(1)).is_err());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MclMap {
    field: LikelihoodField,
    /// `−ln(1 − f·exp(−d²/2σ_hit²))` per cell of the field's raster, then beyond it (the
    /// field's layout), for `f` = [`MclConfig::free_space`]; empty when it is 0.
    free_space: Vec<f32>,
    area: [f64; 2],
    /// Indices of the distance field's cells whose centres are free (see `free_clearance`).
    free_cells: Vec<u32>,
    /// The configuration's parameters the map was built with ([`MapParameters::of`]).
    parameters: MapParameters,
}

/// The parameters of an [`MclConfig`] that an [`MclMap`] depends on, compared bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct MapParameters([u64; 7]);

impl MapParameters {
    fn of(config: &MclConfig) -> Self {
        MapParameters(
            [
                config.resolution,
                config.max_distance,
                config.z_hit,
                config.z_rand,
                config.sigma_hit,
                config.free_clearance,
                config.free_space,
            ]
            .map(f64::to_bits),
        )
    }
}

impl MclMap {
    /// The map of `obstacles` (as from `Scene::colliders()`, boundary walls included) over a
    /// `width × height` area for filters configured by `config` (its `resolution`,
    /// `max_distance`, `z_hit`, `z_rand`, `sigma_hit`, `free_clearance` and `free_space`).
    ///
    /// Errors: an invalid configuration or area (naming the field), or a map without free
    /// space at `free_clearance`.
    pub fn new(
        obstacles: &[Obstacle],
        width: f64,
        height: f64,
        config: &MclConfig,
    ) -> Result<Self> {
        config.validate()?;
        let distances = DistanceField::new(
            obstacles,
            width,
            height,
            config.resolution,
            config.max_distance,
        )?;
        let free_cells = free_cells(&distances, width, height, config.free_clearance);
        if free_cells.is_empty() {
            return Err(SimError::invalid(
                "free_clearance",
                config.free_clearance,
                "leaves no free space in the map to sample particles from",
            ));
        }
        let free_space = if config.free_space > 0.0 {
            let (f, sigma) = (config.free_space, config.sigma_hit);
            let cost = |d: f64| -(1.0 - f * (-0.5 * (d / sigma).powi(2)).exp()).ln() as f32;
            (distances.cells().iter().map(|&d| cost(f64::from(d))))
                .chain([cost(distances.max_distance())])
                .collect()
        } else {
            Vec::new()
        };
        let field = LikelihoodField::new(
            distances,
            config.z_hit,
            config.z_rand,
            config.sigma_hit,
            SONAR_RANGE,
        );
        Ok(MclMap {
            field,
            free_space,
            area: [width, height],
            free_cells,
            parameters: MapParameters::of(config),
        })
    }

    /// The sensor model over the map's raster.
    pub fn likelihood_field(&self) -> &LikelihoodField {
        &self.field
    }

    /// Whether filters configured by `config` can use this map: the parameters it was built
    /// with are `config`'s, bit for bit.
    pub fn fits(&self, config: &MclConfig) -> bool {
        self.parameters == MapParameters::of(config)
    }
}

/// Monte Carlo localisation of the robot in a known map from odometry and the 16 sonars.
///
/// Each step: [`Mcl::predict`] moves every particle by a noisy sample of the odometry
/// increment; [`Mcl::update`] weights the particles by the likelihood field of the readings
/// (each reading r below the range gives points on the arc of radius r across its cone,
/// the likeliest of which counts; readings at the range are skipped, or weighed as silent
/// cones with [`MclConfig::free_space`]; log-likelihoods are summed over the beams), then
/// resamples by low-variance resampling when
/// the effective sample size is low, replacing a fraction `max(0, 1 − w_fast/w_slow)` of the
/// particles by random poses in the free space (augmented MCL).
///
/// ```
/// use ibsr_core::Rng;
/// use ibsr_sim::{localisation::{Mcl, MclConfig}, sonar::{ring_readings, SonarTarget}, Pose, Scene};
///
/// let scene = Scene::builtin("maze4x4")?;
/// let map = scene.colliders();
/// let targets: Vec<SonarTarget> = map.iter().map(SonarTarget::new).collect();
/// let truth = Pose::new(0.75, 0.75, 0.0);
/// let mut rng = Rng::new(1);
/// let mut mcl = Mcl::new(&map, scene.width(), scene.height(), MclConfig::default(), Some(truth), &mut rng)?;
/// let mut readings = [0.0; 16];
/// ring_readings(truth, &targets, &mut readings);
/// mcl.predict(truth, truth, &mut rng); // standing still
/// mcl.update(&readings, &mut rng);
/// let est = mcl.estimate();
/// assert!((est.x - truth.x).hypot(est.y - truth.y) < 0.1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct Mcl {
    config: MclConfig,
    /// Shared with every other filter of the same map ([`MclMap`]).
    map: Arc<MclMap>,
    particles: Vec<Pose>,
    /// Normalised weights (sum 1).
    weights: Vec<f64>,
    /// Scratch: per-particle log-likelihoods, then resampled particles.
    log_likelihood: Vec<f64>,
    /// Scratch: per-particle costs of the readings at the range ([`MclConfig::free_space`]),
    /// and the sample points of those readings' cones (robot frame, cell units).
    free_space_cost: Vec<f64>,
    silent_points: Vec<[f64; 2]>,
    resampled: Vec<Pose>,
    /// Scratch of the weighting.
    weighting: WeightingScratch,
    w_slow: f64,
    w_fast: f64,
}

impl Mcl {
    /// A filter for the map `obstacles` (as from `Scene::colliders()`, boundary walls
    /// included) over a `width × height` area, initialised around `start` (spread by
    /// `initial_std_*`) or, for `None`, uniformly over the free space.
    ///
    /// Errors: an invalid configuration or area (naming the field), or a map without free
    /// space at `free_clearance`.
    pub fn new(
        obstacles: &[Obstacle],
        width: f64,
        height: f64,
        config: MclConfig,
        start: Option<Pose>,
        rng: &mut Rng,
    ) -> Result<Self> {
        let map = MclMap::new(obstacles, width, height, &config)?;
        Self::with_map(Arc::new(map), config, start, rng)
    }

    /// [`Mcl::new`] on a map built before (and shared with other filters): the same filter,
    /// drawing the same numbers from `rng`, without rasterising the map again.
    ///
    /// Errors: an invalid configuration (naming the field), or one that the map was not
    /// built for ([`MclMap::fits`]; named `mcl map`).
    pub fn with_map(
        map: Arc<MclMap>,
        config: MclConfig,
        start: Option<Pose>,
        rng: &mut Rng,
    ) -> Result<Self> {
        config.validate()?;
        if !map.fits(&config) {
            return Err(SimError::invalid(
                "mcl map",
                "a map of other parameters",
                "must be built with this configuration's resolution, max_distance, z_hit, \
                 z_rand, sigma_hit, free_clearance and free_space",
            ));
        }
        let n = config.particles;
        let mut mcl = Mcl {
            config,
            map,
            particles: Vec::with_capacity(n),
            weights: vec![1.0 / n as f64; n],
            log_likelihood: vec![0.0; n],
            free_space_cost: Vec::new(),
            silent_points: Vec::new(),
            resampled: Vec::with_capacity(n),
            weighting: WeightingScratch::default(),
            w_slow: 0.0,
            w_fast: 0.0,
        };
        mcl.reset(start, rng);
        Ok(mcl)
    }

    /// The map this filter shares with the others built on it.
    pub fn map(&self) -> &Arc<MclMap> {
        &self.map
    }

    /// Re-initialises the particles around `start` or, for `None`, uniformly over the free
    /// space; equal weights, and the likelihood averages forgotten.
    pub fn reset(&mut self, start: Option<Pose>, rng: &mut Rng) {
        let n = self.config.particles;
        self.particles.clear();
        match start {
            Some(p) => {
                let (sxy, sth) = (self.config.initial_std_xy, self.config.initial_std_theta);
                self.particles.extend((0..n).map(|_| {
                    Pose::new(
                        p.x + sxy * rng.normal(),
                        p.y + sxy * rng.normal(),
                        wrap_angle(p.theta + sth * rng.normal()),
                    )
                }));
            }
            None => {
                for _ in 0..n {
                    let p = self.random_free_pose(rng);
                    self.particles.push(p);
                }
            }
        }
        self.weights.fill(1.0 / n as f64);
        self.w_slow = 0.0;
        self.w_fast = 0.0;
    }

    /// The configuration.
    pub fn config(&self) -> &MclConfig {
        &self.config
    }

    /// The sensor model over the map's raster.
    pub fn likelihood_field(&self) -> &LikelihoodField {
        &self.map.field
    }

    /// The particles' poses.
    pub fn particles(&self) -> &[Pose] {
        &self.particles
    }

    /// The particles' normalised weights (they sum to 1).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The slow and the fast averages `(w_slow, w_fast)` of the measurement likelihood
    /// (augmented MCL; both 0 after a reset, until the first update with an echo): when the
    /// fast one falls below the slow one, resampling replaces a fraction
    /// `1 − w_fast/w_slow` of the particles by random free poses. What each update averages
    /// is the weighted mean over the particles of the per-beam geometric mean likelihood
    /// `p_i^(1/beams)` (see [`Mcl::update`]).
    pub fn likelihood_averages(&self) -> (f64, f64) {
        (self.w_slow, self.w_fast)
    }

    /// The motion update: moves every particle by its own noisy sample of the odometry
    /// increment from `odometry_prev` to `odometry_next` (the odometry's estimates of the
    /// pose before and after the step).
    pub fn predict(&mut self, odometry_prev: Pose, odometry_next: Pose, rng: &mut Rng) {
        let inc = OdometryIncrement::between(odometry_prev, odometry_next);
        let motion = self.config.motion.unwrap_or(DEFAULT_MOTION);
        motion.move_all(&inc, &mut self.particles, rng);
    }

    /// The measurement update with the 16 sonar readings (m; readings at or above the sonar
    /// range carry no endpoint: they are skipped, or weighed as silent cones when
    /// [`MclConfig::free_space`] > 0; NaN readings are skipped): reweights, then resamples
    /// when the effective sample size is at most `resample_threshold · particles`. Without
    /// any reading that counts, nothing changes; without an echo, the likelihood averages
    /// stay as they were.
    pub fn update(&mut self, readings: &[f64; N_SONARS], rng: &mut Rng) {
        // Arc points of the beams in the robot frame, beam by beam, scaled to cell units; NaN
        // readings are treated as missing.
        let arc = self.config.arc_points;
        let field = &self.map.field;
        let scale = 1.0 / field.distances().resolution();
        let arc_point = |m: &crate::robot::SonarMount, r: f64, k: usize| {
            let offset = if arc == 1 {
                0.0
            } else {
                SONAR_APERTURE * (k as f64 / (arc - 1) as f64 - 0.5)
            };
            let (s, c) = libm::sincos(m.angle + offset);
            [(m.x + r * c) * scale, (m.y + r * s) * scale]
        };
        let mut points = [[0.0; 2]; N_SONARS * MAX_ARC_POINTS];
        let mut n_beams = 0;
        // The cones of the readings at the range, when they count (free_space > 0): each
        // one beam of FREE_SPACE_RANGES arcs.
        let free_arc = arc * FREE_SPACE_RANGES;
        let silent = &mut self.silent_points;
        silent.clear();
        let free_space = !self.map.free_space.is_empty();
        for (&r, m) in readings.iter().zip(SONAR_MOUNTS.iter()) {
            if (0.0..SONAR_RANGE).contains(&r) {
                for k in 0..arc {
                    points[n_beams * arc + k] = arc_point(m, r, k);
                }
                n_beams += 1;
            } else if free_space && r >= SONAR_RANGE {
                for j in 0..FREE_SPACE_RANGES {
                    let range = SONAR_RANGE * (j + 1) as f64 / FREE_SPACE_RANGES as f64;
                    silent.extend((0..arc).map(|k| arc_point(m, range, k)));
                }
            }
        }
        if n_beams == 0 && silent.is_empty() {
            return;
        }
        let (particles, scratch, silent) =
            (&self.particles, &mut self.weighting, &self.silent_points);
        let ll = &mut self.log_likelihood;
        let best = if n_beams > 0 {
            let points = &points[..n_beams * arc];
            weigh(field, field.log_p(), particles, points, arc, scratch, ll)
        } else {
            ll.fill(0.0);
            0.0
        };
        // A silent cone's cost is its sample point's nearest an obstacle: the largest
        // −ln(1 − f·q). A particle's weight is multiplied by exp(least cost − its cost).
        let costs = &mut self.free_space_cost;
        let least = if !silent.is_empty() {
            costs.resize(particles.len(), 0.0);
            let table = &self.map.free_space;
            weigh(field, table, particles, silent, free_arc, scratch, costs);
            costs.iter().fold(f64::INFINITY, |a, &c| a.min(c))
        } else {
            costs.clear();
            0.0
        };
        // The averages w_slow and w_fast follow the weighted mean of the per-beam geometric
        // mean likelihood p_i^(1/beams) of the echoes: the likelihood of all beams would change
        // by orders of magnitude with the number of readings below the range, and fewer echoes
        // (a corridor opening up) would look like a kidnapping. The silent cones' factors (at
        // most 1, not densities) are left out of them, and without an echo they stay.
        // w_i ∝ w_i · exp(ll_i − best), computed as the per-beam factor exp((ll_i − best)/beams)
        // to the power beams: one exponential per particle instead of two (the power differs
        // from the exponential by a few units in the last place).
        let beams = n_beams.max(1) as f64;
        let mut w_avg = 0.0;
        for (w, ll) in self.weights.iter_mut().zip(self.log_likelihood.iter()) {
            let per_beam = libm::exp((ll - best) / beams);
            w_avg += *w * per_beam;
            *w *= power(per_beam, n_beams);
        }
        // The silent cones' factors (no cost without them: `costs` is empty).
        for (w, cost) in self.weights.iter_mut().zip(costs.iter()) {
            *w *= libm::exp(least - cost);
        }
        let total: f64 = self.weights.iter().sum();
        w_avg *= libm::exp(best / beams);
        for w in &mut self.weights {
            *w /= total;
        }
        if n_beams == 0 {
            // No echo: nothing for the averages.
        } else if self.w_slow == 0.0 {
            // The first update since a reset starts both averages at the measured value
            // (Thrun et al. start them at 0, which forbids injection for the first
            // ~1/alpha_slow updates, as w_fast rises faster than w_slow).
            self.w_slow = w_avg;
            self.w_fast = w_avg;
        } else {
            self.w_slow += self.config.alpha_slow * (w_avg - self.w_slow);
            self.w_fast += self.config.alpha_fast * (w_avg - self.w_fast);
        }
        let n = self.particles.len() as f64;
        let effective = 1.0 / self.weights.iter().map(|w| w * w).sum::<f64>();
        if effective <= self.config.resample_threshold * n {
            self.resample(rng);
        }
    }

    /// Low-variance resampling (Thrun et al., table 4.4) of all but a fraction
    /// `max(0, 1 − w_fast/w_slow)` of the particles (rounded stochastically); the rest are
    /// random free poses. Leaves equal weights.
    fn resample(&mut self, rng: &mut Rng) {
        let n = self.particles.len();
        let inject = if self.w_slow > 0.0 {
            (1.0 - self.w_fast / self.w_slow).max(0.0)
        } else {
            0.0
        };
        let n_random = if inject > 0.0 {
            ((inject * n as f64 + rng.uniform()).floor() as usize).min(n)
        } else {
            0
        };
        let n_kept = n - n_random;
        self.resampled.clear();
        if n_kept > 0 {
            let step = 1.0 / n_kept as f64;
            let mut target = rng.uniform() * step;
            let mut cumulative = self.weights[0];
            let mut i = 0;
            for _ in 0..n_kept {
                while target > cumulative && i + 1 < n {
                    i += 1;
                    cumulative += self.weights[i];
                }
                self.resampled.push(self.particles[i]);
                target += step;
            }
        }
        for _ in 0..n_random {
            let p = self.random_free_pose(rng);
            self.resampled.push(p);
        }
        std::mem::swap(&mut self.particles, &mut self.resampled);
        self.weights.fill(1.0 / n as f64);
    }

    /// A pose uniformly distributed over the free cells (uniform within the cell, any
    /// heading).
    fn random_free_pose(&self, rng: &mut Rng) -> Pose {
        let distances = self.map.field.distances();
        let (nx, _) = distances.shape();
        let free = &self.map.free_cells;
        let k = free[rng.below(free.len())] as usize;
        let c = distances.cell_centre(k % nx, k / nx);
        let res = distances.resolution();
        let x = (c[0] + (rng.uniform() - 0.5) * res).clamp(0.0, self.map.area[0]);
        let y = (c[1] + (rng.uniform() - 0.5) * res).clamp(0.0, self.map.area[1]);
        let theta = wrap_angle((rng.uniform() - 0.5) * std::f64::consts::TAU);
        Pose::new(x, y, theta)
    }

    /// The weighted mean pose (circular mean of the headings).
    pub fn estimate(&self) -> Pose {
        let [x, y, s, c] = self.weighted_means();
        Pose::new(x, y, s.atan2(c))
    }

    /// How spread out the particles are about [`Mcl::estimate`].
    pub fn spread(&self) -> Spread {
        let [x, y, s, c] = self.weighted_means();
        let d2: f64 = (self.particles.iter().zip(&self.weights))
            .map(|(p, w)| w * ((p.x - x).powi(2) + (p.y - y).powi(2)))
            .sum();
        let r = s.hypot(c).min(1.0);
        Spread {
            position: d2.sqrt(),
            heading: (-2.0 * r.ln()).sqrt(),
        }
    }

    /// The weighted means of the particles' x, y, and the sine and cosine of their headings.
    fn weighted_means(&self) -> [f64; 4] {
        let mut means = [0.0; 4];
        for (p, w) in self.particles.iter().zip(&self.weights) {
            let (sp, cp) = libm::sincos(p.theta);
            means[0] += w * p.x;
            means[1] += w * p.y;
            means[2] += w * sp;
            means[3] += w * cp;
        }
        means
    }
}

/// The scratch of [`weigh_beams`], one entry per particle of a block in each array (one array
/// per quantity, so that the loops over the particles compile to vector instructions).
#[derive(Debug, Clone, Default)]
struct WeightingScratch {
    /// The particles' positions in cell units, and the cosines and sines of their headings.
    u: Vec<f64>,
    v: Vec<f64>,
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// The table's indices of one beam's arc points: `arc` per particle, particle
    /// by particle.
    cells: Vec<u32>,
    /// The sums over the beams so far (log-likelihoods, or costs).
    sums: Vec<f32>,
}

/// [`weigh_arcs`] with the instructions of the machine's CPU: with AVX2 (x86-64, detected at
/// run time) the particle loops take four `f64` at a time instead of SSE2's two. The same
/// operations in the same order, without fused multiply-adds (AVX2 does not enable FMA, and
/// Rust never contracts `a * b + c`), so the results are the same bit for bit on either path
/// (the unit test below runs both).
fn weigh(
    field: &LikelihoodField,
    table: &[f32],
    particles: &[Pose],
    points: &[[f64; 2]],
    arc: usize,
    scratch: &mut WeightingScratch,
    log_likelihood: &mut [f64],
) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe {
            weigh_avx2(
                field,
                table,
                particles,
                points,
                arc,
                scratch,
                log_likelihood,
            )
        };
    }
    weigh_arcs(
        field,
        table,
        particles,
        points,
        arc,
        scratch,
        log_likelihood,
    )
}

/// [`weigh_arcs`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn weigh_avx2(
    field: &LikelihoodField,
    table: &[f32],
    particles: &[Pose],
    points: &[[f64; 2]],
    arc: usize,
    scratch: &mut WeightingScratch,
    log_likelihood: &mut [f64],
) -> f64 {
    weigh_arcs(
        field,
        table,
        particles,
        points,
        arc,
        scratch,
        log_likelihood,
    )
}

/// [`weigh_beams`], with a copy of its loops for the default and the axis-only arc sizes,
/// and for a silent cone of the default arc (3 × [`FREE_SPACE_RANGES`] points), where the
/// number of points per beam is known to the compiler.
#[inline(always)]
fn weigh_arcs(
    field: &LikelihoodField,
    table: &[f32],
    particles: &[Pose],
    points: &[[f64; 2]],
    arc: usize,
    scratch: &mut WeightingScratch,
    log_likelihood: &mut [f64],
) -> f64 {
    match arc {
        1 => weigh_blocks(field, table, particles, points, 1, scratch, log_likelihood),
        3 => weigh_blocks(field, table, particles, points, 3, scratch, log_likelihood),
        SILENT_CONE_POINTS => weigh_blocks(
            field,
            table,
            particles,
            points,
            SILENT_CONE_POINTS,
            scratch,
            log_likelihood,
        ),
        _ => weigh_blocks(
            field,
            table,
            particles,
            points,
            arc,
            scratch,
            log_likelihood,
        ),
    }
}

/// The points of a silent cone with the default arc ([`MclConfig::free_space`]).
const SILENT_CONE_POINTS: usize = 3 * FREE_SPACE_RANGES;

/// Particles per block of [`weigh_beams`]: the scratch of a block (four `f64`, `arc` cells
/// and a sum per particle; 24 KB with the default 3 arc points, 43 KB for the 12 points of a
/// silent cone) stays in the L1 data cache (or nearly) through the beams' passes, and a
/// filter's scratch does not grow with its particles.
const BLOCK: usize = 512;

/// [`weigh_beams`] block by block of [`BLOCK`] particles; returns the largest sum. Each
/// particle's is computed from its own pose alone, so the blocks do not change it.
#[inline(always)]
fn weigh_blocks(
    field: &LikelihoodField,
    table: &[f32],
    particles: &[Pose],
    points: &[[f64; 2]],
    arc: usize,
    scratch: &mut WeightingScratch,
    log_likelihood: &mut [f64],
) -> f64 {
    let mut best = f64::NEG_INFINITY;
    for (block, lls) in particles
        .chunks(BLOCK)
        .zip(log_likelihood.chunks_mut(BLOCK))
    {
        best = best.max(weigh_beams(field, table, block, points, arc, scratch, lls));
    }
    best
}

/// Stores in `log_likelihood` each particle's sum over the beams, `arc` points each in
/// `points` (robot frame, cell units), of the largest `table` entry among a beam's points'
/// cells, in beam order; returns the largest sum. With the likelihood field's `ln p` table
/// that is the log-likelihood of the echoes (a beam's likeliest point); with the free-space
/// cost table, the cost of the silent cones (a cone's point nearest an obstacle).
///
/// Beam by beam over all the particles (rather than particle by particle): the cells of a
/// beam's arc points for every particle come from one branch-free loop over the particles
/// (their positions and headings one array each), which the compiler turns into vector
/// instructions; the table lookups, the maximum over the arc and the sum follow in a second
/// loop. Every particle's arithmetic, and so every result, is that of its endpoints written
/// out one at a time (the unit test below checks it bit for bit). `#[inline(always)]` so
/// that each call with a constant `arc` gets its own copy of the loops for that number of
/// points.
#[inline(always)]
fn weigh_beams(
    field: &LikelihoodField,
    table: &[f32],
    particles: &[Pose],
    points: &[[f64; 2]],
    arc: usize,
    scratch: &mut WeightingScratch,
    log_likelihood: &mut [f64],
) -> f64 {
    let n = particles.len();
    let WeightingScratch {
        u,
        v,
        cos,
        sin,
        cells,
        sums,
    } = scratch;
    u.clear();
    v.clear();
    cos.clear();
    sin.clear();
    for p in particles {
        let (s, c) = libm::sincos(p.theta);
        let [pu, pv] = field.distances().to_cell_units([p.x, p.y]);
        u.push(pu);
        v.push(pv);
        cos.push(c);
        sin.push(s);
    }
    sums.clear();
    sums.resize(n, 0.0);
    cells.resize(arc * n, 0);
    let indexer = field.indexer();
    for beam in points.chunks_exact(arc) {
        let particle = u.iter().zip(v.iter()).zip(cos.iter().zip(sin.iter()));
        for (cells, ((&u, &v), (&c, &s))) in cells.chunks_exact_mut(arc).zip(particle) {
            for (cell, &[e0, e1]) in cells.iter_mut().zip(beam) {
                *cell = indexer.index(u + c * e0 - s * e1, v + s * e0 + c * e1);
            }
        }
        // ln p falls with the distance: the arc point nearest an obstacle is the likeliest.
        // The first point's, then the larger of that and each further point's: the maximum,
        // as the table holds no NaN.
        for (sum, cells) in sums.iter_mut().zip(cells.chunks_exact(arc)) {
            let mut beam_ll = table[cells[0] as usize];
            for &cell in &cells[1..] {
                let ll = table[cell as usize];
                // Not f32::max: its NaN handling costs here.
                beam_ll = if ll > beam_ll { ll } else { beam_ll };
            }
            *sum += beam_ll;
        }
    }
    let mut best = f64::NEG_INFINITY;
    for (ll, sum) in log_likelihood.iter_mut().zip(sums.iter()) {
        *ll = f64::from(*sum);
        best = best.max(*ll);
    }
    best
}

/// `x` to the power `n` by repeated squaring: the same operations in every build
/// (`f64::powi` leaves its precision to the platform and the compiler).
fn power(x: f64, n: usize) -> f64 {
    let (mut result, mut base, mut n) = (1.0, x, n);
    while n > 0 {
        if n & 1 == 1 {
            result *= base;
        }
        base *= base;
        n >>= 1;
    }
    result
}

/// The cells of `distances` whose centres lie in the `width × height` area at least
/// `clearance` from every obstacle.
fn free_cells(distances: &DistanceField, width: f64, height: f64, clearance: f64) -> Vec<u32> {
    let (nx, ny) = distances.shape();
    let mut free = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let c = distances.cell_centre(i, j);
            let inside = (0.0..=width).contains(&c[0]) && (0.0..=height).contains(&c[1]);
            if inside && f64::from(distances.cells()[j * nx + i]) >= clearance {
                free.push((j * nx + i) as u32);
            }
        }
    }
    free
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;

    /// Each particle's log-likelihood written out one endpoint at a time, the cell found by
    /// the floor of the coordinates.
    fn reference(
        field: &LikelihoodField,
        table: &[f32],
        particles: &[Pose],
        points: &[[f64; 2]],
        arc: usize,
    ) -> Vec<f64> {
        let far = *table.last().unwrap();
        let (nx, ny) = field.distances().shape();
        particles
            .iter()
            .map(|p| {
                let (s, c) = libm::sincos(p.theta);
                let [u, v] = field.distances().to_cell_units([p.x, p.y]);
                let mut sum = 0.0f32;
                for beam in points.chunks_exact(arc) {
                    let mut beam_ll = f32::NEG_INFINITY;
                    for e in beam {
                        let (eu, ev) = (u + c * e[0] - s * e[1], v + s * e[0] + c * e[1]);
                        let (i, j) = (eu.floor(), ev.floor());
                        let inside = (0.0..nx as f64).contains(&i) && (0.0..ny as f64).contains(&j);
                        let ll = if inside {
                            table[j as usize * nx + i as usize]
                        } else {
                            far
                        };
                        beam_ll = beam_ll.max(ll);
                    }
                    sum += beam_ll;
                }
                f64::from(sum)
            })
            .collect()
    }

    /// The portable weighting, and where the CPU has it the AVX2 one, give the reference's
    /// log-likelihoods bit for bit, for particles in and around the raster — 37 of them (the
    /// vector loops' remainders) and 1100 (two whole blocks and a part) — and 1, 3 and 5 arc
    /// points, with one scratch reused throughout; and so for the silent cones' cost table
    /// (`free_space`) with their 12 points per cone.
    #[test]
    fn every_weighting_path_is_the_endpoint_by_endpoint_model_bit_for_bit() {
        let maze = Scene::builtin("maze4x4").unwrap();
        let config = MclConfig {
            free_space: 0.5,
            ..MclConfig::default()
        };
        let map = MclMap::new(&maze.colliders(), maze.width(), maze.height(), &config).unwrap();
        let field = map.likelihood_field();
        let scale = 1.0 / field.distances().resolution();
        let mut rng = Rng::new(11);
        let mut scratch = WeightingScratch::default();
        for n in [37, 2 * BLOCK + 76] {
            let particles: Vec<Pose> = (0..n)
                .map(|_| {
                    let x = rng.uniform() * (maze.width() + 3.0) - 1.5;
                    let y = rng.uniform() * (maze.height() + 3.0) - 1.5;
                    Pose::new(x, y, (rng.uniform() - 0.5) * std::f64::consts::TAU)
                })
                .collect();
            let tables = [(field.log_p(), 3), (field.log_p(), 1), (field.log_p(), 5)];
            let silent = (&map.free_space[..], 3 * FREE_SPACE_RANGES);
            assert_eq!(silent.0.len(), field.log_p().len());
            for (table, arc) in tables.into_iter().chain([silent]) {
                let points: Vec<[f64; 2]> = (0..7 * arc)
                    .map(|_| {
                        let (r, a) = (rng.uniform() * SONAR_RANGE, rng.uniform() * 7.0);
                        [r * a.cos() * scale, r * a.sin() * scale]
                    })
                    .collect();
                let want = reference(field, table, &particles, &points, arc);
                let want_best = want.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let mut got = vec![0.0; n];
                let best = weigh_arcs(
                    field,
                    table,
                    &particles,
                    &points,
                    arc,
                    &mut scratch,
                    &mut got,
                );
                assert_eq!(got, want, "portable, {n} particles, arc {arc}");
                assert_eq!(best, want_best);
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx2") {
                    got.fill(0.0);
                    // SAFETY: the CPU has AVX2, checked just above.
                    let best = unsafe {
                        weigh_avx2(
                            field,
                            table,
                            &particles,
                            &points,
                            arc,
                            &mut scratch,
                            &mut got,
                        )
                    };
                    assert_eq!(got, want, "avx2, {n} particles, arc {arc}");
                    assert_eq!(best, want_best);
                }
            }
        }
    }

    #[test]
    fn power_is_repeated_multiplication() {
        for n in 0..=16 {
            for x in [0.0, 1e-300, 0.3, 0.999, 1.0] {
                let product = (0..n).fold(1.0f64, |p, _| p * x);
                let got = power(x, n);
                assert!((got - product).abs() <= 1e-14 * product + 1e-300, "{x}^{n}");
            }
        }
    }
}
