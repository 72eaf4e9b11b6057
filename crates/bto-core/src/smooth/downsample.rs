use crate::geom::Point;
use crate::world::CollisionWorld;

/// Greedy vertex reduction. From the anchor, walk forward while the segment
/// anchor → next vertex is free; at the first blocked vertex the previous
/// vertex becomes a kept breakpoint and the new anchor.
///
/// The input path must be collision free segment by segment (as every
/// planner's output is); then so is the result, and it is never longer.
pub fn downsample<W: CollisionWorld + ?Sized>(world: &W, path: &[Point]) -> Vec<Point> {
    if path.len() <= 2 {
        return path.to_vec();
    }
    let mut out = vec![path[0]];
    let mut anchor = 0;
    let mut k = 1;
    while k < path.len() {
        if k == anchor + 1 || world.segment_free(&path[anchor], &path[k]) {
            k += 1;
        } else {
            anchor = k - 1;
            out.push(path[anchor]);
        }
    }
    out.push(path[path.len() - 1]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::GridWorld;

    #[test]
    fn straightens_free_zigzag_to_one_segment() {
        let w = GridWorld::from_cells(10, 10, vec![false; 100]).unwrap();
        let path: Vec<Point> =
            (0..10).map(|i| Point::new(i as f64 + 0.5, if i % 2 == 0 { 1.5 } else { 2.5 }, 0.0)).collect();
        let d = downsample(&w, &path);
        assert_eq!(d, vec![path[0], path[9]]);
    }
}
