//! Where the short labels of a drawing go (an edge's probability beside its arrow): each at the
//! first of its candidate places where its box covers neither what must stay readable (the
//! nodes, the title, the legend panel) nor a label placed before it, in the order asked; where
//! every candidate covers something, the one that covers least.

use super::overlay::P2;

/// An axis-aligned box on screen: `[x, y, width, height]` in pixels.
pub type Rect = [f64; 4];

/// One label to place: the size of its box and the centres it may take, best first.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelRequest {
    pub text: String,
    pub size: (f64, f64),
    pub candidates: Vec<P2>,
}

/// The box of a label of `size` centred at `c`.
pub fn centred(c: P2, size: (f64, f64)) -> Rect {
    [c[0] - size.0 * 0.5, c[1] - size.1 * 0.5, size.0, size.1]
}

/// The area two boxes share (0 when they only touch).
pub fn overlap(a: &Rect, b: &Rect) -> f64 {
    let w = (a[0] + a[2]).min(b[0] + b[2]) - a[0].max(b[0]);
    let h = (a[1] + a[3]).min(b[1] + b[3]) - a[1].max(b[1]);
    if w > 0.0 && h > 0.0 { w * h } else { 0.0 }
}

/// The centre chosen for each request, in order (a request without candidates gets none).
pub fn place(requests: &[LabelRequest], keep_clear: &[Rect]) -> Vec<Option<P2>> {
    let mut placed: Vec<Rect> = Vec::with_capacity(requests.len());
    let mut out = Vec::with_capacity(requests.len());
    for r in requests {
        let covered = |c: &P2| {
            let b = centred(*c, r.size);
            keep_clear
                .iter()
                .chain(placed.iter())
                .map(|o| overlap(&b, o))
                .sum::<f64>()
        };
        let mut best: Option<(P2, f64)> = None;
        for c in &r.candidates {
            let area = covered(c);
            if best.is_none_or(|(_, a)| area < a) {
                best = Some((*c, area));
            }
            if area == 0.0 {
                break;
            }
        }
        if let Some((c, _)) = best {
            placed.push(centred(c, r.size));
        }
        out.push(best.map(|(c, _)| c));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(candidates: Vec<P2>) -> LabelRequest {
        LabelRequest {
            text: ".25".into(),
            size: (20.0, 10.0),
            candidates,
        }
    }

    #[test]
    fn overlap_is_the_shared_area() {
        assert_eq!(
            overlap(&[0.0, 0.0, 10.0, 10.0], &[5.0, 5.0, 10.0, 10.0]),
            25.0
        );
        assert_eq!(
            overlap(&[0.0, 0.0, 10.0, 10.0], &[10.0, 0.0, 10.0, 10.0]),
            0.0
        );
        assert_eq!(overlap(&[0.0, 0.0, 10.0, 10.0], &[2.0, 3.0, 1.0, 1.0]), 1.0);
    }

    #[test]
    fn labels_take_the_first_free_place() {
        // The first label takes its first place; the second's first place is the same and is
        // taken, so it takes its second; the third's both places are under the kept box, so it
        // takes the one it covers less of.
        let keep = [[100.0, 0.0, 50.0, 50.0]];
        let got = place(
            &[
                request(vec![[0.0, 0.0], [0.0, 30.0]]),
                request(vec![[5.0, 0.0], [0.0, 30.0]]),
                request(vec![[110.0, 10.0], [152.0, 10.0]]),
                request(vec![]),
            ],
            &keep,
        );
        assert_eq!(
            got,
            vec![
                Some([0.0, 0.0]),
                Some([0.0, 30.0]),
                Some([152.0, 10.0]),
                None
            ]
        );
    }
}
