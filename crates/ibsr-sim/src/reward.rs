//! Reward schemes (docs/design.md §6).

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::sonar::count_within;

/// Which reward a task pays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardKind {
    /// The paper's Eq. 6: `+R` at the goal; `−0.2R` when exactly one sonar reads inside the
    /// safe distance `d`; `−R` when more than one does; `0` otherwise.
    #[default]
    Paper,
    /// The reference framework's shaped reward: `+R` at the goal; `−R` / `−0.2R` when more
    /// than one / exactly one sonar reads inside `d` (as in Eq. 6); otherwise
    /// `+min(5, round(1 + 4/g))` when the step brought the robot more than
    /// `progress_threshold` closer to the goal (`g` = the remaining distance in metres), `−1`
    /// when it moved more than that away, `−0.1` otherwise.
    ///
    /// **Pitfall** (docs/design.md §6.1): with the goal latch and γ = 0.9, a loop that approaches
    /// (up to +5) and retreats (−1) near the goal is worth more than the goal itself, so
    /// learners may learn to circle in front of it instead of entering it.
    Shaped,
}

/// What `n_c` of Eq. 6 counts: the paper's symbol for "the number of obstacles too close"
/// is read two ways (docs/design.md §12.1). Either way `n_c = 1` costs `−0.2R` and `n_c > 1`
/// costs `−R`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PenaltyCount {
    /// The number of sonars reading closer than the safe distance `d` at the end of the
    /// step (no contact needed).
    #[default]
    Sonars,
    /// The text's collision count: a step with a contact counts the contacts since the
    /// task's last reset, this one included, so the first contact costs `−0.2R` and every
    /// later one `−R`; a step without contact costs nothing, however close the sonars read.
    Collisions,
}

/// Reward parameters. `Default` = the paper's values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// The scheme.
    pub kind: RewardKind,
    /// `R` (the paper's 10).
    pub goal_reward: f64,
    /// Safe distance `d` (m): a sonar reading strictly below it counts as too close. The
    /// paper does not give `d`; the default 0.2 m is the wheels task's sonar split.
    pub safe_distance: f64,
    /// Shaped reward only: the change of distance to the goal (m) that counts as progress.
    pub progress_threshold: f64,
    /// What `n_c` counts.
    pub penalty_count: PenaltyCount,
}

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig {
            kind: RewardKind::Paper,
            goal_reward: 10.0,
            safe_distance: 0.2,
            progress_threshold: 0.07,
            penalty_count: PenaltyCount::Sonars,
        }
    }
}

impl RewardConfig {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        if !self.goal_reward.is_finite() {
            return Err(SimError::invalid(
                "reward.goal_reward",
                self.goal_reward,
                "must be finite",
            ));
        }
        crate::error::check_non_negative("reward.safe_distance", self.safe_distance)?;
        crate::error::check_non_negative("reward.progress_threshold", self.progress_threshold)?;
        Ok(())
    }

    /// The reward of a step that ended with the given sonar `readings`, at `distance` from
    /// the goal after being at `previous_distance`, `at_goal` telling whether it is in the
    /// goal region. `contacts` is the number of steps with a contact since the task's last
    /// reset, this step included, when this step had a contact, and 0 when it had none (read
    /// by [`PenaltyCount::Collisions`] only).
    ///
    /// ```
    /// use ibsr_sim::{PenaltyCount, RewardConfig};
    /// let clear = [5.0; 16];
    /// let text = RewardConfig { penalty_count: PenaltyCount::Collisions, ..RewardConfig::default() };
    /// assert_eq!(text.reward(false, &clear, 1, 2.0, 2.0), -2.0); // the first contact
    /// assert_eq!(text.reward(false, &clear, 2, 2.0, 2.0), -10.0); // any later one
    /// assert_eq!(text.reward(false, &[0.1; 16], 0, 2.0, 2.0), 0.0); // close, no contact
    /// assert_eq!(RewardConfig::default().reward(false, &[0.1; 16], 0, 2.0, 2.0), -10.0);
    /// ```
    pub fn reward(
        &self,
        at_goal: bool,
        readings: &[f64],
        contacts: usize,
        previous_distance: f64,
        distance: f64,
    ) -> f64 {
        let r = self.goal_reward;
        if at_goal {
            return r;
        }
        let n_c = match self.penalty_count {
            PenaltyCount::Sonars => count_within(readings, self.safe_distance),
            PenaltyCount::Collisions => contacts,
        };
        // Both schemes pay Eq. 6's penalties; they differ only in what a step without one
        // is worth.
        match n_c {
            0 => {}
            1 => return -0.2 * r,
            _ => return -r,
        }
        match self.kind {
            RewardKind::Paper => 0.0,
            RewardKind::Shaped => {
                let progress = previous_distance - distance;
                if progress > self.progress_threshold {
                    (1.0 + 4.0 / distance.max(1e-9)).round().min(5.0)
                } else if progress < -self.progress_threshold {
                    -1.0
                } else {
                    -0.1
                }
            }
        }
    }
}
