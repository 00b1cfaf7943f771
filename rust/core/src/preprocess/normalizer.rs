//! Observation normalisation after the resize: none, the paper's fixed per-game statistics, or
//! its running EMA normaliser.

use crate::error::{CoreError, Result};

/// Observation normalisation after the resize (values first scaled to [0, 1]).
#[derive(Clone, Debug, PartialEq)]
pub enum Normalizer {
    /// x / 255.
    None,
    /// Per channel (x / 255 - mean) / std, with fixed statistics (the paper's per-game values).
    Fixed { mean: Vec<f32>, std: Vec<f32> },
    /// The paper code's running normaliser: EMA (weight `alpha`) of the frame mean and std,
    /// bias-corrected by 1 - alpha^n, output (x - mean) / (std + 1e-8).
    Running { alpha: f64, mean: f64, std: f64, count: u64 },
}

impl Normalizer {
    pub fn fixed(mean: Vec<f32>, std: Vec<f32>, channels: usize) -> Result<Self> {
        if mean.len() != channels || std.len() != channels {
            return Err(CoreError::invalid(
                "normalize stats",
                format!("mean of length {}, std of length {}", mean.len(), std.len()),
                format!("{channels} values each"),
            ));
        }
        if std.iter().any(|&s| !(s > 0.0) || !s.is_finite()) || mean.iter().any(|m| !m.is_finite()) {
            return Err(CoreError::invalid("normalize stats", format!("std {std:?}"), "finite mean, std > 0"));
        }
        Ok(Normalizer::Fixed { mean, std })
    }

    pub fn running(alpha: f64) -> Result<Self> {
        if !(alpha > 0.0 && alpha < 1.0) {
            return Err(CoreError::invalid("alpha", alpha, "a number in (0, 1)"));
        }
        Ok(Normalizer::Running { alpha, mean: 0.0, std: 0.0, count: 0 })
    }

    /// The normaliser a caller names: `"none"`, `"fixed"` (needs `mean` and `std`, one value per
    /// channel) or `"running"` (EMA weight `alpha`).
    pub fn from_mode(mode: &str, mean: Option<Vec<f32>>, std: Option<Vec<f32>>, alpha: f64, channels: usize) -> Result<Self> {
        match mode {
            "none" => Ok(Normalizer::None),
            "running" => Normalizer::running(alpha),
            "fixed" => match (mean, std) {
                (Some(m), Some(s)) => Normalizer::fixed(m, s, channels),
                _ => Err(CoreError::invalid("normalize", "'fixed' needs mean and std", "give both")),
            },
            other => Err(CoreError::invalid("normalize", format!("{other:?}"), "'fixed', 'running', 'none'")),
        }
    }

    /// The running normaliser's (mean, std, count) before bias correction; `None` otherwise.
    pub fn running_stats(&self) -> Option<(f64, f64, u64)> {
        match self {
            Normalizer::Running { mean, std, count, .. } => Some((*mean, *std, *count)),
            _ => None,
        }
    }

    /// Per-channel affine (scale, offset) applied to raw 0..255 values, for `None` and `Fixed`.
    pub(super) fn affine(&self, channels: usize) -> Option<Vec<(f32, f32)>> {
        match self {
            Normalizer::None => Some(vec![(1.0 / 255.0, 0.0); channels]),
            Normalizer::Fixed { mean, std } => {
                Some(mean.iter().zip(std).map(|(&m, &s)| (1.0 / (255.0 * s), -m / s)).collect())
            }
            Normalizer::Running { .. } => None,
        }
    }

    /// Normalise a whole frame of values already in [0, 1] (CHW, `channels` planes).
    pub fn apply_unit(&mut self, frame: &mut [f32], channels: usize) {
        match self {
            Normalizer::None => {}
            Normalizer::Fixed { mean, std } => {
                let plane = frame.len() / channels.max(1);
                for (c, chunk) in frame.chunks_mut(plane).enumerate() {
                    let (m, s) = (mean[c], std[c]);
                    chunk.iter_mut().for_each(|v| *v = (*v - m) / s);
                }
            }
            Normalizer::Running { alpha, mean, std, count } => {
                let n = frame.len().max(1) as f64;
                let fm = frame.iter().map(|&v| v as f64).sum::<f64>() / n;
                let fv = frame.iter().map(|&v| (v as f64 - fm).powi(2)).sum::<f64>() / n;
                *mean = *mean * *alpha + fm * (1.0 - *alpha);
                *std = *std * *alpha + fv.sqrt() * (1.0 - *alpha);
                *count += 1;
                let corr = 1.0 - alpha.powi((*count).min(i32::MAX as u64) as i32);
                let (um, us) = (*mean / corr, *std / corr);
                let (m, inv) = (um as f32, (1.0 / (us + 1e-8)) as f32);
                frame.iter_mut().for_each(|v| *v = (*v - m) * inv);
            }
        }
    }

    /// Forget the running statistics.
    pub fn reset(&mut self) {
        if let Normalizer::Running { mean, std, count, .. } = self {
            *mean = 0.0;
            *std = 0.0;
            *count = 0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{test_config as cfg, Color, Crop, Frame, Preprocessor};
    use super::*;

    #[test]
    fn fixed_normaliser_uses_channel_stats() {
        let img = vec![51u8; 4 * 3]; // 0.2
        let crop = Crop { top: 0, bottom: 2, left: 0, right: 2 };
        let norm = Normalizer::fixed(vec![0.1, 0.2, 0.3], vec![0.5, 0.25, 0.1], 3).unwrap();
        let mut p = Preprocessor::new(cfg(2, 2, crop, 1, 1, Color::Rgb), norm).unwrap();
        let mut out = vec![0.0; 3];
        p.process(Frame::Rgb(&img), None, &mut out).unwrap();
        for (o, e) in out.iter().zip([0.2, 0.0, -1.0]) {
            assert!((o - e).abs() < 1e-5, "{out:?}");
        }
        assert!(Normalizer::fixed(vec![0.0; 3], vec![0.0, 1.0, 1.0], 3).is_err());
        assert!(Normalizer::fixed(vec![0.0; 2], vec![1.0; 2], 3).is_err());
    }

    #[test]
    fn running_normaliser_statistics_are_bias_corrected_emas() {
        let mut n = Normalizer::running(0.9).unwrap();
        let mut f1 = vec![0.0, 1.0, 0.0, 1.0]; // mean 0.5, std 0.5
        n.apply_unit(&mut f1, 1);
        // after one frame the corrected stats equal the frame's own
        for (v, e) in f1.iter().zip([-1.0, 1.0, -1.0, 1.0]) {
            assert!((v - e).abs() < 1e-5);
        }
        let mut f2 = vec![1.0, 1.0, 1.0, 1.0]; // mean 1, std 0
        n.apply_unit(&mut f2, 1);
        let (m, s) = match &n {
            Normalizer::Running { mean, std, count, .. } => {
                assert_eq!(*count, 2);
                (*mean / (1.0 - 0.81), *std / (1.0 - 0.81))
            }
            _ => unreachable!(),
        };
        let em = (0.5 * 0.1 * 0.9 + 1.0 * 0.1) / 0.19;
        let es = (0.5 * 0.1 * 0.9) / 0.19;
        assert!((m - em).abs() < 1e-12 && (s - es).abs() < 1e-12);
        assert!(((f2[0] as f64) - (1.0 - em) / (es + 1e-8)).abs() < 1e-5);
        assert!(Normalizer::running(1.0).is_err());
        assert_eq!(n.running_stats().map(|s| s.2), Some(2));
        n.reset();
        assert!(matches!(n, Normalizer::Running { count: 0, .. }));
    }

    #[test]
    fn modes_are_named_and_fixed_needs_its_statistics() {
        assert_eq!(Normalizer::from_mode("none", None, None, 0.5, 3).unwrap(), Normalizer::None);
        assert!(matches!(Normalizer::from_mode("running", None, None, 0.5, 3), Ok(Normalizer::Running { count: 0, .. })));
        let fixed = Normalizer::from_mode("fixed", Some(vec![0.5]), Some(vec![0.25]), 0.5, 1).unwrap();
        assert_eq!(fixed, Normalizer::Fixed { mean: vec![0.5], std: vec![0.25] });
        assert_eq!(fixed.running_stats(), None);
        let err = Normalizer::from_mode("fixed", None, Some(vec![1.0]), 0.5, 1).unwrap_err().to_string();
        assert_eq!(err, "invalid normalize: 'fixed' needs mean and std; allowed: give both");
        let err = Normalizer::from_mode("batch", None, None, 0.5, 1).unwrap_err().to_string();
        assert_eq!(err, "invalid normalize: \"batch\"; allowed: 'fixed', 'running', 'none'");
    }
}
