//! Picking: which point or region node is under the cursor, found on the CPU from the same
//! projection the GPU used (`View`), so no readback is needed and it works the same on both targets.

use ergoscan_core::render::View;

/// Pixels around the cursor a point may be to be picked.
pub const PICK_RADIUS_PX: f64 = 6.0;

/// The point of `points` nearest the cursor `at` (pixels of the view) within `radius` pixels; of
/// points equally near, the one closest to the eye. `None` when nothing is near.
pub fn pick_point(view: &View, points: &[[f64; 3]], at: [f64; 2], radius: f64) -> Option<usize> {
    let r2 = radius * radius;
    let mut best: Option<(f64, f64, usize)> = None;
    for (i, p) in points.iter().enumerate() {
        let c = view.to_camera(*p);
        if c[2] < view.near() {
            continue;
        }
        let px = view.camera_to_pixel(c);
        let d2 = (px[0] - at[0]).powi(2) + (px[1] - at[1]).powi(2);
        if d2 > r2 {
            continue;
        }
        // Prefer the nearer to the eye among points within a pixel of the best.
        let better = match best {
            None => true,
            Some((bd2, bz, _)) => {
                if (d2.sqrt() - bd2.sqrt()).abs() <= 1.0 {
                    c[2] < bz
                } else {
                    d2 < bd2
                }
            }
        };
        if better {
            best = Some((d2, c[2], i));
        }
    }
    best.map(|b| b.2)
}

/// The node among `nodes` (positions) whose centre is within `radius` pixels of `at`, nearest first.
pub fn pick_node(view: &View, nodes: &[[f64; 3]], at: [f64; 2], radius: f64) -> Option<usize> {
    nodes
        .iter()
        .enumerate()
        .filter_map(|(i, p)| {
            let px = view.project(*p)?;
            let d = ((px[0] - at[0]).powi(2) + (px[1] - at[1]).powi(2)).sqrt();
            (d <= radius).then_some((d, i))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, i)| i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ergoscan_core::render::CameraSpec;

    fn view() -> View {
        View::new(
            &CameraSpec {
                eye: Some([0.0, -10.0, 0.0]),
                target: Some([0.0, 0.0, 0.0]),
                fov_y_deg: Some(40.0),
                up: Some([0.0, 0.0, 1.0]),
            },
            Some(([-1.0; 3], [1.0; 3])),
            [0.0, 0.0, 400.0, 400.0],
        )
        .unwrap()
    }

    #[test]
    fn picks_the_point_under_the_cursor_and_the_front_one_of_two() {
        let v = view();
        let centre = v.project([0.0; 3]).unwrap();
        assert!((centre[0] - 200.0).abs() < 1e-9 && (centre[1] - 200.0).abs() < 1e-9);
        // Two points on the line of sight: the nearer (y = -1) wins; a far-off one never.
        let points = [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.9, 0.0, 0.9]];
        assert_eq!(pick_point(&v, &points, centre, PICK_RADIUS_PX), Some(1));
        assert_eq!(pick_point(&v, &points, [10.0, 10.0], PICK_RADIUS_PX), None);
        let far = v.project([0.9, 0.0, 0.9]).unwrap();
        assert_eq!(pick_point(&v, &points, far, PICK_RADIUS_PX), Some(2));
    }

    #[test]
    fn picks_the_nearest_node() {
        let v = view();
        let nodes = [[0.0; 3], [0.5, 0.0, 0.0]];
        let p = v.project([0.45, 0.0, 0.0]).unwrap();
        assert_eq!(pick_node(&v, &nodes, p, 20.0), Some(1));
        assert_eq!(pick_node(&v, &nodes, [0.0, 0.0], 20.0), None);
    }
}
