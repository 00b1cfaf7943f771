//! Area-resize weights, as OpenCV's INTER_AREA computes them (`computeResizeAreaTab`).

/// The source pixels each output pixel averages over, on one axis, as in OpenCV's INTER_AREA
/// (`computeResizeAreaTab`): fractional coverage at the ends of each cell.
#[derive(Clone, Debug, PartialEq)]
pub struct AreaAxis {
    /// For output i: taps[offsets[i]..offsets[i + 1]].
    pub offsets: Vec<usize>,
    /// (source index, weight), weights of one output summing to 1.
    pub taps: Vec<(usize, f32)>,
}

impl AreaAxis {
    pub fn new(src: usize, dst: usize) -> Self {
        assert!(dst >= 1 && src >= dst, "area resize only reduces: {src} -> {dst}");
        let scale = src as f64 / dst as f64;
        let mut offsets = Vec::with_capacity(dst + 1);
        let mut taps = Vec::new();
        offsets.push(0);
        for d in 0..dst {
            let f1 = d as f64 * scale;
            let f2 = f1 + scale;
            let cell = scale.min(src as f64 - f1);
            let s2 = (f2.floor() as usize).min(src - 1);
            let s1 = (f1.ceil() as usize).min(s2);
            if s1 as f64 - f1 > 1e-3 {
                taps.push((s1 - 1, ((s1 as f64 - f1) / cell) as f32));
            }
            for s in s1..s2 {
                taps.push((s, (1.0 / cell) as f32));
            }
            if f2 - s2 as f64 > 1e-3 {
                taps.push((s2, ((f2 - s2 as f64).min(1.0).min(cell) / cell) as f32));
            }
            offsets.push(taps.len());
        }
        AreaAxis { offsets, taps }
    }

    /// Fixed-width layout for the hot loop: (starts, weights, width) with
    /// `out[i] = sum_k weights[i * width + k] * src[starts[i] + k]`; zero weights pad short cells.
    pub fn padded(&self, src: usize) -> (Vec<usize>, Vec<f32>, usize) {
        let width = (0..self.len()).map(|i| self.taps_of(i).len()).max().unwrap_or(1).max(1);
        let mut starts = Vec::with_capacity(self.len());
        let mut weights = vec![0.0f32; self.len() * width];
        for i in 0..self.len() {
            let taps = self.taps_of(i);
            let start = taps[0].0.min(src - width);
            starts.push(start);
            for &(s, w) in taps {
                weights[i * width + (s - start)] += w;
            }
        }
        (starts, weights, width)
    }

    pub fn taps_of(&self, i: usize) -> &[(usize, f32)] {
        &self.taps[self.offsets[i]..self.offsets[i + 1]]
    }

    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One axis of the resize in the hot loop's fixed-width layout (see [`AreaAxis::padded`]).
#[derive(Clone, Debug)]
pub(super) struct Taps {
    pub(super) starts: Vec<usize>,
    pub(super) weights: Vec<f32>,
    pub(super) width: usize,
}

impl Taps {
    pub(super) fn new(src: usize, dst: usize) -> Self {
        let (starts, weights, width) = AreaAxis::new(src, dst).padded(src);
        Taps { starts, weights, width }
    }

    pub(super) fn of(&self, i: usize) -> (usize, &[f32]) {
        (self.starts[i], &self.weights[i * self.width..(i + 1) * self.width])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_axis_integer_scale_is_plain_average() {
        let a = AreaAxis::new(160, 80);
        assert_eq!(a.len(), 80);
        for i in 0..80 {
            assert_eq!(a.taps_of(i), &[(2 * i, 0.5), (2 * i + 1, 0.5)]);
        }
    }

    #[test]
    fn area_axis_fractional_weights_cover_each_cell() {
        // 5 -> 2: cells [0, 2.5) and [2.5, 5).
        let a = AreaAxis::new(5, 2);
        assert_eq!(a.taps_of(0), &[(0, 0.4), (1, 0.4), (2, 0.2)]);
        assert_eq!(a.taps_of(1), &[(2, 0.2), (3, 0.4), (4, 0.4)]);
        for src in [84usize, 96, 160, 188, 210] {
            let a = AreaAxis::new(src, 80);
            for i in 0..80 {
                let s: f32 = a.taps_of(i).iter().map(|t| t.1).sum();
                assert!((s - 1.0).abs() < 1e-5, "{src}: {s}");
            }
        }
    }
}
