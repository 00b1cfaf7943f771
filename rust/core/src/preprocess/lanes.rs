//! Pixel encodings shared by the palette tables and the kernel's hot loops.

use super::luma;

/// The fourth 16-bit lane of a packed pixel: set for a palette index with no known colour.
pub(super) const UNKNOWN_LANE: u64 = 1 << 48;

#[inline(always)]
pub(super) fn pack_rgb(r: u8, g: u8, b: u8) -> u64 {
    r as u64 | (g as u64) << 16 | (b as u64) << 32
}

/// Per-lane max of two packed pixels.
#[inline(always)]
pub(super) fn max_lanes(a: u64, b: u64) -> u64 {
    let mut out = 0;
    for shift in [0, 16, 32, 48] {
        out |= ((a >> shift) & 0xffff).max((b >> shift) & 0xffff) << shift;
    }
    out
}

/// `cells[i] = sum of acc[i * fx .. (i + 1) * fx]`; returns the OR of all cells.
#[inline]
pub(super) fn sum_cells(cells: &mut [u64], acc: &[u64], fx: usize) -> u64 {
    #[inline(always)]
    fn fixed<const K: usize>(cells: &mut [u64], acc: &[u64]) -> u64 {
        let mut any = 0;
        for (d, c) in cells.iter_mut().zip(acc.chunks_exact(K)) {
            let mut v = 0;
            for &x in c {
                v += x;
            }
            *d = v;
            any |= v;
        }
        any
    }
    match fx {
        1 => fixed::<1>(cells, acc),
        2 => fixed::<2>(cells, acc),
        3 => fixed::<3>(cells, acc),
        4 => fixed::<4>(cells, acc),
        _ => {
            let mut any = 0;
            for (d, c) in cells.iter_mut().zip(acc.chunks_exact(fx)) {
                *d = c.iter().sum();
                any |= *d;
            }
            any
        }
    }
}

/// A pixel as four float lanes: [R, G, B, unknown] (or [Y, Y, Y, unknown]).
pub(super) type Px = [f32; 4];

#[inline(always)]
pub(super) fn fma4(acc: &mut Px, w: f32, p: &Px) {
    for l in 0..4 {
        acc[l] += w * p[l];
    }
}

#[inline(always)]
pub(super) fn max4(a: &Px, b: &Px) -> Px {
    [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2]), a[3].max(b[3])]
}

#[inline(always)]
pub(super) fn rgb_px(p: &[u8], gray: bool) -> Px {
    if gray {
        let y = luma(p[0], p[1], p[2]) as f32;
        [y, y, y, 0.0]
    } else {
        [p[0] as f32, p[1] as f32, p[2] as f32, 0.0]
    }
}
