//! How crowded a scene's colliders are: the pairs of them whose bounding boxes overlap.
//!
//! rapier's broad phase keeps a pair for every two colliders whose (loosened) bounding boxes
//! overlap, static ones included, so ten thousand obstacles stacked on one spot ask for
//! hundreds of megabytes on the first step, and a few tens of thousands for gigabytes. The
//! pairs are counted here with a bounding-volume hierarchy — in time proportional to the
//! obstacles and the pairs, never to the square of the obstacles — and the count stops once
//! it passes the limit, so that checking a hostile scene costs no more than the limit.

use rapier2d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier2d::parry::partitioning::{Bvh, BvhBuildStrategy};

use crate::scene::{MAX_CROWDED_PAIRS, Obstacle};

/// The number of pairs of `obstacles` whose bounding boxes, each loosened by `margin` (m),
/// overlap (touching counts), or `limit + 1` if there are more than `limit`.
pub(crate) fn crowded_pairs(obstacles: &[Obstacle], margin: f32, limit: usize) -> usize {
    let boxes: Vec<Aabb> = obstacles
        .iter()
        .map(|o| {
            let (pose, shape) = crate::shapes::obstacle_shape(o);
            shape.aabb(&pose).loosened(margin)
        })
        .collect();
    let tree = Bvh::from_leaves(BvhBuildStrategy::Binned, &boxes);
    let mut pairs = 0;
    for (i, b) in boxes.iter().enumerate() {
        // Each pair is met from both of its boxes (and each box meets itself): count it once.
        for j in tree.intersect_aabb(b) {
            if j as usize > i {
                pairs += 1;
                if pairs > limit {
                    return pairs;
                }
            }
        }
    }
    pairs
}

/// Checks that at most [`MAX_CROWDED_PAIRS`] pairs of `obstacles` have overlapping bounding
/// boxes, each loosened by `margin` (m); the error message gives the count and the limit.
pub(crate) fn check_crowding(obstacles: &[Obstacle], margin: f32) -> Result<(), String> {
    let pairs = crowded_pairs(obstacles, margin, MAX_CROWDED_PAIRS);
    if pairs > MAX_CROWDED_PAIRS {
        Err(format!(
            "too tightly packed: more than the limit of {MAX_CROWDED_PAIRS} pairs of its {} \
             obstacles have overlapping bounding boxes{} (rapier's broad phase keeps them all)",
            obstacles.len(),
            if margin > 0.0 {
                format!(" within {margin} m")
            } else {
                String::new()
            }
        ))
    } else {
        Ok(())
    }
}
