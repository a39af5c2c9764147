//! A small grid world without physics (docs/design.md §6's `grid` task reduced to cells), for
//! tests, examples, benchmarks and fast experiments.

use crate::env::{Env, Transition};
use crate::error::{Error, Result};
use crate::moves::MOVES;
use crate::space::StateSpace;

/// A grid of square cells with wall cells, a start and a goal.
///
/// - State: the cell `(x, y)`, two input variables of sizes `(width, height)`; index
///   `x + width · y`. `y` grows upwards (row 0 is the bottom row).
/// - Actions: the 9 [`MOVES`]. A move into a wall or off the grid leaves the robot where it is
///   and counts as a collision; so does a diagonal move whose two orthogonal neighbours are not
///   both free (no squeezing past a wall corner).
/// - Reward (the paper's Eq. 6 without sonars, R = 10 by default): `+R` on a step that ends on
///   the goal cell (`terminated`, even if the move was blocked there), otherwise `−R` on a
///   collision, 0 otherwise.
/// - Heuristic `I(s'_a)`: Euclidean distance, in metres, from the centre of the neighbour cell
///   of move `a` (whether or not it is free: the learner does not know the walls) to the centre
///   of the goal cell.
///
/// ```
/// use ibsr_core::{Env, gridworld::GridWorld};
/// let mut grid = GridWorld::parse("...G\n.##.\nS...")?;
/// let s = grid.reset(0)?;
/// assert_eq!(grid.state_space().features(s)?, vec![0, 0]);
/// let t = grid.step(2)?; // N
/// assert_eq!((t.reward, t.collision), (0.0, false));
/// let t = grid.step(0)?; // E into a wall
/// assert_eq!((t.reward, t.collision), (-10.0, true));
/// # Ok::<(), ibsr_core::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct GridWorld {
    width: usize,
    height: usize,
    cell_size: f64,
    reward: f64,
    wall: Vec<bool>,
    start: [usize; 2],
    goal: [usize; 2],
    space: StateSpace,
    cell: [usize; 2],
}

impl GridWorld {
    /// A `width × height` grid with the given wall cells, start and goal (cells `[x, y]`).
    /// Cell size 0.5 m, R = 10.
    pub fn new(
        width: usize,
        height: usize,
        walls: &[[usize; 2]],
        start: [usize; 2],
        goal: [usize; 2],
    ) -> Result<Self> {
        let space = StateSpace::new(vec![width, height])?;
        let mut wall = vec![false; width * height];
        let inside = |c: [usize; 2]| c[0] < width && c[1] < height;
        for &w in walls {
            if !inside(w) {
                return Err(Error::invalid(
                    "wall",
                    format!("{w:?}"),
                    "wall cells must lie inside the grid",
                ));
            }
            wall[w[0] + width * w[1]] = true;
        }
        for (name, c) in [("start", start), ("goal", goal)] {
            if !inside(c) {
                return Err(Error::invalid(
                    name,
                    format!("{c:?}"),
                    "must lie inside the grid",
                ));
            }
            if wall[c[0] + width * c[1]] {
                return Err(Error::invalid(
                    name,
                    format!("{c:?}"),
                    "must not be a wall cell",
                ));
            }
        }
        Ok(GridWorld {
            width,
            height,
            cell_size: 0.5,
            reward: 10.0,
            wall,
            start,
            goal,
            space,
            cell: start,
        })
    }

    /// A grid from text: one line per row, **top row first**; `#` wall, `S` start, `G` goal,
    /// `.` (or space) free. All lines must have the same length; exactly one `S` and one `G`.
    pub fn parse(text: &str) -> Result<Self> {
        let lines: Vec<&str> = text
            .lines()
            .map(str::trim_end)
            .filter(|l| !l.is_empty())
            .collect();
        let height = lines.len();
        let width = lines.first().map_or(0, |l| l.chars().count());
        let (mut walls, mut start, mut goal) = (Vec::new(), None, None);
        for (row, line) in lines.iter().enumerate() {
            if line.chars().count() != width {
                return Err(Error::InvalidConfig(format!(
                    "grid line {} has {} cells, expected {width}",
                    row + 1,
                    line.chars().count()
                )));
            }
            let y = height - 1 - row;
            for (x, ch) in line.chars().enumerate() {
                let slot = match ch {
                    '#' => {
                        walls.push([x, y]);
                        continue;
                    }
                    'S' => &mut start,
                    'G' => &mut goal,
                    '.' | ' ' => continue,
                    other => {
                        return Err(Error::InvalidConfig(format!(
                            "grid line {} column {}: unknown cell `{other}` (use # . S G)",
                            row + 1,
                            x + 1
                        )));
                    }
                };
                if slot.replace([x, y]).is_some() {
                    return Err(Error::InvalidConfig(format!(
                        "grid line {} column {}: a second `{ch}`",
                        row + 1,
                        x + 1
                    )));
                }
            }
        }
        let start = start.ok_or_else(|| Error::InvalidConfig("grid has no start `S`".into()))?;
        let goal = goal.ok_or_else(|| Error::InvalidConfig("grid has no goal `G`".into()))?;
        GridWorld::new(width, height, &walls, start, goal)
    }

    /// Sets the cell size in metres (finite, > 0); it scales positions and the heuristic.
    pub fn with_cell_size(mut self, cell_size: f64) -> Result<Self> {
        if !(cell_size.is_finite() && cell_size > 0.0) {
            return Err(Error::invalid(
                "cell_size",
                cell_size,
                "must be a finite number > 0",
            ));
        }
        self.cell_size = cell_size;
        Ok(self)
    }

    /// Sets the reward magnitude `R` (finite, ≥ 0).
    pub fn with_reward(mut self, reward: f64) -> Result<Self> {
        crate::error::check_non_negative("reward", reward)?;
        self.reward = reward;
        Ok(self)
    }

    /// Width in cells.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in cells.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The current cell `[x, y]`.
    pub fn cell(&self) -> [usize; 2] {
        self.cell
    }

    /// The goal cell.
    pub fn goal(&self) -> [usize; 2] {
        self.goal
    }

    /// The start cell.
    pub fn start(&self) -> [usize; 2] {
        self.start
    }

    /// The least number of moves from the start to the goal cell (`None`: unreachable), by
    /// this grid's own rules: no move into a wall or off the grid, no diagonal past a wall
    /// corner ([`crate::moves::shortest_moves`]).
    ///
    /// ```
    /// use ibsr_core::gridworld::GridWorld;
    /// // Under the wall: E, E, E, then NE and N (the NE past the wall's east end from (2, 0)
    /// // would cut its corner).
    /// assert_eq!(GridWorld::parse("....G\n.##..\nS....")?.optimal_moves(), Some(5));
    /// # Ok::<(), ibsr_core::Error>(())
    /// ```
    pub fn optimal_moves(&self) -> Option<usize> {
        crate::moves::shortest_moves(
            self.width,
            self.height,
            self.start,
            |c| c == self.goal,
            |c, (dx, dy)| !self.is_blocked(c, dx, dy),
        )
    }

    /// Whether the move `(dx, dy)` from cell `c` is blocked: into a wall or off the grid, or
    /// a diagonal whose two orthogonal neighbours are not both free.
    fn is_blocked(&self, c: [usize; 2], dx: i64, dy: i64) -> bool {
        let (x, y) = (c[0] as i64, c[1] as i64);
        !self.is_free(x + dx, y + dy)
            || (dx != 0 && dy != 0 && !(self.is_free(x + dx, y) && self.is_free(x, y + dy)))
    }

    /// Whether `[x, y]` is a free cell of the grid (inside and not a wall).
    pub fn is_free(&self, x: i64, y: i64) -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < self.width
            && (y as usize) < self.height
            && !self.wall[x as usize + self.width * y as usize]
    }

    fn state_of(&self, c: [usize; 2]) -> usize {
        c[0] + self.width * c[1]
    }

    fn centre(&self, x: f64, y: f64) -> [f64; 2] {
        [(x + 0.5) * self.cell_size, (y + 0.5) * self.cell_size]
    }
}

impl Env for GridWorld {
    fn state_space(&self) -> &StateSpace {
        &self.space
    }

    fn n_actions(&self) -> usize {
        MOVES.len()
    }

    /// Back to the start cell (the grid is deterministic: `seed` is not used).
    fn reset(&mut self, _seed: u64) -> Result<usize> {
        self.cell = self.start;
        Ok(self.state_of(self.cell))
    }

    fn step(&mut self, action: usize) -> Result<Transition> {
        let &(dx, dy) = MOVES.get(action).ok_or(Error::ActionOutOfRange {
            action,
            n_actions: MOVES.len(),
        })?;
        let (x, y) = (self.cell[0] as i64, self.cell[1] as i64);
        let blocked = self.is_blocked(self.cell, dx, dy);
        if !blocked {
            self.cell = [(x + dx) as usize, (y + dy) as usize];
        }
        let at_goal = self.cell == self.goal;
        // The goal comes first (as in the paper's Eq. 6 and the reference framework): a
        // blocked move made on the goal cell still ends there, and the goal latch logs the
        // rest of the episode at this step's reward, which must then be +R.
        let reward = if at_goal {
            self.reward
        } else if blocked {
            -self.reward
        } else {
            0.0
        };
        Ok(Transition {
            next_state: self.state_of(self.cell),
            reward,
            terminated: at_goal,
            truncated: false,
            collision: blocked,
        })
    }

    fn heuristic(&self, out: &mut [f64]) {
        let g = self.centre(self.goal[0] as f64, self.goal[1] as f64);
        for (o, &(dx, dy)) in out.iter_mut().zip(&MOVES) {
            let p = self.centre(
                self.cell[0] as f64 + dx as f64,
                self.cell[1] as f64 + dy as f64,
            );
            *o = (p[0] - g[0]).hypot(p[1] - g[1]);
        }
    }

    fn position(&self) -> [f64; 2] {
        self.centre(self.cell[0] as f64, self.cell[1] as f64)
    }
}
