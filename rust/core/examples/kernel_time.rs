//! Times the fused preprocessing kernel on a synthetic Atari-sized frame (no Python involved).
use saac_core::preprocess::{Color, Crop, Frame, Normalizer, Palette, PreprocessConfig, Preprocessor};
use std::time::Instant;

fn main() {
    let frame: Vec<u8> = (0..210 * 160 * 3).map(|i| (i * 7 % 251) as u8).collect();
    let only = std::env::var("KERNEL_ONLY").ok();
    for (top, bottom) in [(30, 190), (12, 200)] {
        if only.as_deref().is_some_and(|o| o != format!("{top}")) {
            continue;
        }
        let cfg = PreprocessConfig {
            in_height: 210,
            in_width: 160,
            crop: Crop { top, bottom, left: 0, right: 160 },
            out_height: 80,
            out_width: 80,
            color: Color::Rgb,
        };
        let mut p = Preprocessor::new(cfg, Normalizer::None).unwrap();
        let mut out = vec![0.0; p.out_len()];
        let n = if only.is_some() { 20000 } else { 2000 };
        let t = Instant::now();
        for _ in 0..(if only.is_some() { 0 } else { n }) {
            p.process(Frame::Rgb(&frame), None, &mut out).unwrap();
        }
        println!("rgb crop ({top}, {bottom}): {:.1} us/frame", t.elapsed().as_secs_f64() / n as f64 * 1e6);
        let idx: Vec<u8> = (0..210 * 160).map(|i| ((i * 13 % 97) * 2) as u8).collect();
        let rgb: Vec<u8> = idx.iter().flat_map(|&i| [i, i / 2, 255 - i]).collect();
        let mut pal = Palette::default();
        pal.learn(&idx, &rgb).unwrap();
        let t = Instant::now();
        for _ in 0..n {
            p.process(Frame::Indexed(&idx, &pal), None, &mut out).unwrap();
        }
        println!("indexed crop ({top}, {bottom}): {:.1} us/frame", t.elapsed().as_secs_f64() / n as f64 * 1e6);
    }
}
