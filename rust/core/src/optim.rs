//! Fused optimizer steps on tensors shared with PyTorch.
//!
//! torch's RMSprop walks each parameter's memory nine times (one tensor op per term, and a
//! temporary for the denominator); [`rmsprop_step`] reads a parameter, its gradient and its state
//! once and writes them once, element by element, with torch's formula term for term. It works
//! in place on the caller's CPU tensors (no copy, no autograd: an optimizer step runs under
//! `torch.no_grad()`), float32 or float64, contiguous.

use std::ffi::c_void;

use tch::{Device, Kind, Tensor};

use crate::error::{CoreError, Result};

/// The hyperparameters of one RMSprop parameter group, as `torch.optim.RMSprop` names them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RmsPropSettings {
    pub lr: f64,
    pub alpha: f64,
    pub eps: f64,
    pub weight_decay: f64,
    pub momentum: f64,
    pub centered: bool,
    pub maximize: bool,
}

impl RmsPropSettings {
    fn check(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.alpha) {
            return Err(CoreError::invalid("alpha", self.alpha, "a number in [0, 1]"));
        }
        for (name, v) in [("lr", self.lr), ("eps", self.eps), ("weight_decay", self.weight_decay), ("momentum", self.momentum)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CoreError::invalid(name, v, "a finite number >= 0"));
            }
        }
        Ok(())
    }
}

/// The element types the fused step runs on.
trait Element: Copy + std::ops::Add<Output = Self> + std::ops::Sub<Output = Self> + std::ops::Mul<Output = Self> + std::ops::Div<Output = Self> + std::ops::Neg<Output = Self> + PartialOrd {
    fn of(v: f64) -> Self;
    fn sqrt(self) -> Self;
    /// `self * a + b` rounded once, as the fused multiply-adds of torch's vectorised kernels.
    fn mul_add(self, a: Self, b: Self) -> Self;
}

/// `Element` for a float type: its own `sqrt` and `mul_add` (one rounding).
macro_rules! element {
    ($t:ty) => {
        impl Element for $t {
            fn of(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn mul_add(self, a: Self, b: Self) -> Self {
                <$t>::mul_add(self, a, b)
            }
        }
    };
}

element!(f32);
element!(f64);

/// The settings in the element type, each scalar rounded once as torch rounds a Python float.
#[derive(Clone, Copy)]
struct Scalars<T> {
    neg_lr: T,
    alpha: T,
    one_minus_alpha: T,
    eps: T,
    weight_decay: T,
    momentum: T,
    maximize: bool,
}

/// One parameter's memory and its state's: the parameter, its gradient, the square average, the
/// gradient average (empty unless centered) and the momentum buffer (empty without momentum).
struct Slices<'a, T> {
    p: &'a mut [T],
    g: &'a [T],
    v: &'a mut [T],
    m: &'a mut [T],
    b: &'a mut [T],
}

/// torch's `lerp(a, b, w)`: `a + w (b - a)` for |w| < 0.5, else `b - (b - a)(1 - w)`, each
/// product-and-sum one fused multiply-add as in its vectorised kernel.
#[inline(always)]
fn lerp<T: Element>(a: T, b: T, w: T) -> T {
    let abs_w = if w < T::of(0.0) { -w } else { w };
    if abs_w < T::of(0.5) { w.mul_add(b - a, a) } else { (-(b - a)).mul_add(T::of(1.0) - w, b) }
}

/// One parameter's step; `CENTERED`, `MOMENTUM` and `DECAY` are compile-time so the loop has no
/// branch on them.
///
/// Term for term as `torch.optim.rmsprop._single_tensor_rmsprop` on torch's vectorised CPU
/// kernels, whose `addcmul`, `lerp` and `add(alpha=)` each round a product and a sum once (a
/// fused multiply-add): `g = (maximize ? -grad : grad) + weight_decay * p`;
/// `v = alpha v + (1 - alpha) g g`; centered: `m = lerp(m, g, 1 - alpha)`,
/// `d = sqrt(v - m m) + eps`, else `d = sqrt(v) + eps`; with momentum `b = momentum b + g / d`,
/// `p = p - lr b`, else `p = p + (-lr g) / d`.
#[inline(always)]
fn kernel<T: Element, const CENTERED: bool, const MOMENTUM: bool, const DECAY: bool>(s: Slices<'_, T>, c: Scalars<T>) {
    let Slices { p, g, v, m, b } = s;
    for i in 0..p.len() {
        let mut gi = if c.maximize { -g[i] } else { g[i] };
        if DECAY {
            gi = p[i].mul_add(c.weight_decay, gi);
        }
        let vi = (c.one_minus_alpha * gi).mul_add(gi, v[i] * c.alpha);
        v[i] = vi;
        let d = if CENTERED {
            let mi = lerp(m[i], gi, c.one_minus_alpha);
            m[i] = mi;
            (-mi).mul_add(mi, vi).sqrt() + c.eps
        } else {
            vi.sqrt() + c.eps
        };
        if MOMENTUM {
            let bi = b[i] * c.momentum + gi / d;
            b[i] = bi;
            p[i] = bi.mul_add(c.neg_lr, p[i]);
        } else {
            p[i] = p[i] + (c.neg_lr * gi) / d;
        }
    }
}

/// [`kernel`] compiled for processors with FMA and AVX2 (one vector fused multiply-add per
/// `mul_add`), chosen at run time; elsewhere `mul_add` is libm's exact `fma`, slower.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn kernel_fma<T: Element, const CENTERED: bool, const MOMENTUM: bool, const DECAY: bool>(s: Slices<'_, T>, c: Scalars<T>) {
    kernel::<T, CENTERED, MOMENTUM, DECAY>(s, c)
}

fn dispatch<T: Element, const CENTERED: bool, const MOMENTUM: bool, const DECAY: bool>(s: Slices<'_, T>, c: Scalars<T>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the processor has the features kernel_fma is compiled for.
        return unsafe { kernel_fma::<T, CENTERED, MOMENTUM, DECAY>(s, c) };
    }
    kernel::<T, CENTERED, MOMENTUM, DECAY>(s, c)
}

/// A tensor's memory as a mutable slice, after the checks [`rmsprop_step`] makes.
///
/// SAFETY: the caller has checked that `t` is a defined, contiguous CPU tensor of `T`'s kind with
/// `n` elements, that no other slice handed out for this step aliases it, and that nothing else
/// touches its memory during the step (the binding holds the GIL).
#[allow(clippy::mut_from_ref)] // torch's tensors are shared handles to mutable memory; the checks above stand in for the borrow
unsafe fn slice_of<T>(t: &Tensor, n: usize) -> &mut [T] {
    if n == 0 {
        return &mut [];
    }
    std::slice::from_raw_parts_mut(t.data_ptr() as *mut T, n)
}

fn check_tensor(t: &Tensor, what: &'static str, kind: Kind, n: i64) -> Result<()> {
    if !t.defined() {
        return Err(CoreError::invalid(what, "an undefined tensor", "a tensor"));
    }
    if t.device() != Device::Cpu {
        return Err(CoreError::invalid(what, format!("a tensor on {:?}", t.device()), "a CPU tensor (torch's own step runs elsewhere)"));
    }
    if t.kind() != kind {
        return Err(CoreError::invalid(what, format!("{:?}", t.kind()), format!("{kind:?}, the parameter's dtype")));
    }
    if t.numel() as i64 != n {
        return Err(CoreError::Shape { what, got: t.numel(), expected: n as usize });
    }
    if !t.is_contiguous() {
        return Err(CoreError::invalid(what, "a non-contiguous tensor", "a contiguous tensor"));
    }
    Ok(())
}

/// One RMSprop step (torch's `RMSprop.step` for one parameter group) over every parameter given,
/// in place: `params[i]`, `square_avgs[i]`, and `grad_avgs[i]` (centered) and
/// `momentum_buffers[i]` (momentum > 0) are updated from `grads[i]`. `grad_avgs` must be empty
/// unless `centered`, `momentum_buffers` unless `momentum > 0`.
pub fn rmsprop_step(params: &[Tensor], grads: &[Tensor], square_avgs: &[Tensor], grad_avgs: &[Tensor], momentum_buffers: &[Tensor], s: &RmsPropSettings) -> Result<()> {
    s.check()?;
    let n = params.len();
    let count = |what: &'static str, got: usize, expected: usize| if got == expected { Ok(()) } else { Err(CoreError::Shape { what, got, expected }) };
    count("grads", grads.len(), n)?;
    count("square_avgs", square_avgs.len(), n)?;
    count("grad_avgs (one per parameter when centered, none otherwise)", grad_avgs.len(), if s.centered { n } else { 0 })?;
    count("momentum_buffers (one per parameter when momentum > 0, none otherwise)", momentum_buffers.len(), if s.momentum > 0.0 { n } else { 0 })?;
    // every check before any write: a bad argument leaves every tensor as it was
    for i in 0..n {
        let p = &params[i];
        if !p.defined() {
            return Err(CoreError::invalid("params", "an undefined tensor", "a tensor"));
        }
        let kind = p.kind();
        if kind != Kind::Float && kind != Kind::Double {
            return Err(CoreError::invalid("params", format!("{kind:?}"), "float32 or float64 tensors"));
        }
        let numel = p.numel() as i64;
        check_tensor(p, "params", kind, numel)?;
        check_tensor(&grads[i], "grads", kind, numel)?;
        check_tensor(&square_avgs[i], "square_avgs", kind, numel)?;
        let mut ptrs: Vec<*mut c_void> = vec![p.data_ptr(), grads[i].data_ptr(), square_avgs[i].data_ptr()];
        if s.centered {
            check_tensor(&grad_avgs[i], "grad_avgs", kind, numel)?;
            ptrs.push(grad_avgs[i].data_ptr());
        }
        if s.momentum > 0.0 {
            check_tensor(&momentum_buffers[i], "momentum_buffers", kind, numel)?;
            ptrs.push(momentum_buffers[i].data_ptr());
        }
        if numel > 0 {
            // [start, end) of each tensor's memory: any overlap (the same memory, or views into one buffer) is refused
            let bytes = numel as usize * p.kind().elt_size_in_bytes();
            let mut spans: Vec<(usize, usize)> = ptrs.iter().map(|&q| (q as usize, q as usize + bytes)).collect();
            spans.sort();
            if spans.windows(2).any(|w| w[1].0 < w[0].1) {
                return Err(CoreError::invalid("params", "a parameter whose gradient or state shares its memory", "distinct tensors for the parameter, its gradient and each state"));
            }
        }
    }
    for i in 0..n {
        match params[i].kind() {
            Kind::Float => step_one::<f32>(i, params, grads, square_avgs, grad_avgs, momentum_buffers, s),
            _ => step_one::<f64>(i, params, grads, square_avgs, grad_avgs, momentum_buffers, s),
        }
    }
    Ok(())
}

fn step_one<T: Element>(i: usize, params: &[Tensor], grads: &[Tensor], square_avgs: &[Tensor], grad_avgs: &[Tensor], momentum_buffers: &[Tensor], s: &RmsPropSettings) {
    let n = params[i].numel();
    let c = Scalars {
        neg_lr: T::of(-s.lr),
        alpha: T::of(s.alpha),
        one_minus_alpha: T::of(1.0 - s.alpha),
        eps: T::of(s.eps),
        weight_decay: T::of(s.weight_decay),
        momentum: T::of(s.momentum),
        maximize: s.maximize,
    };
    // SAFETY: rmsprop_step checked each tensor (defined, CPU, this kind, n elements, contiguous)
    // and that the ones used here are distinct.
    let (p, g, v) = unsafe { (slice_of::<T>(&params[i], n), &*slice_of::<T>(&grads[i], n), slice_of::<T>(&square_avgs[i], n)) };
    let (centered, momentum, decay) = (s.centered, s.momentum > 0.0, s.weight_decay != 0.0);
    let m: &mut [T] = if centered { unsafe { slice_of::<T>(&grad_avgs[i], n) } } else { &mut [] };
    let b: &mut [T] = if momentum { unsafe { slice_of::<T>(&momentum_buffers[i], n) } } else { &mut [] };
    let slices = Slices { p, g, v, m, b };
    match (centered, momentum, decay) {
        (true, true, false) => dispatch::<T, true, true, false>(slices, c),
        (true, false, false) => dispatch::<T, true, false, false>(slices, c),
        (false, true, false) => dispatch::<T, false, true, false>(slices, c),
        (false, false, false) => dispatch::<T, false, false, false>(slices, c),
        (true, true, true) => dispatch::<T, true, true, true>(slices, c),
        (true, false, true) => dispatch::<T, true, false, true>(slices, c),
        (false, true, true) => dispatch::<T, false, true, true>(slices, c),
        (false, false, true) => dispatch::<T, false, false, true>(slices, c),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(centered: bool, momentum: f64) -> RmsPropSettings {
        RmsPropSettings { lr: 0.1, alpha: 0.9, eps: 0.01, weight_decay: 0.0, momentum, centered, maximize: false }
    }

    #[test]
    fn one_step_by_hand() {
        // p = 1, g = 2: v = 0.1 * 4 = 0.4; centered m = 0.2, d = sqrt(0.4 - 0.04) + 0.01 = 0.61;
        // momentum 0.5: b = 2 / 0.61, p = 1 - 0.1 * b
        let p = Tensor::from_slice(&[1.0f64]);
        let g = Tensor::from_slice(&[2.0f64]);
        let (v, m, b) = (p.zeros_like(), p.zeros_like(), p.zeros_like());
        rmsprop_step(&[p.shallow_clone()], &[g], &[v.shallow_clone()], &[m.shallow_clone()], &[b.shallow_clone()], &settings(true, 0.5)).unwrap();
        let get = |t: &Tensor| t.double_value(&[0]);
        assert!((get(&v) - 0.4).abs() < 1e-15);
        assert!((get(&m) - 0.2).abs() < 1e-15);
        let d = 0.36f64.sqrt() + 0.01;
        assert!((get(&b) - 2.0 / d).abs() < 1e-12);
        assert!((get(&p) - (1.0 - 0.1 * 2.0 / d)).abs() < 1e-12);
    }

    #[test]
    fn plain_rmsprop_without_momentum_or_centering() {
        let p = Tensor::from_slice(&[1.0f32, -1.0]);
        let g = Tensor::from_slice(&[0.5f32, 0.0]);
        let v = p.zeros_like();
        rmsprop_step(&[p.shallow_clone()], &[g], &[v.shallow_clone()], &[], &[], &settings(false, 0.0)).unwrap();
        let d = (0.1f32 * 0.25).sqrt() + 0.01;
        assert!((p.double_value(&[0]) as f32 - (1.0 - 0.1 * (0.5 / d))).abs() < 1e-6);
        assert_eq!(p.double_value(&[1]), -1.0, "a zero gradient leaves the parameter where it was");
    }

    #[test]
    fn bad_arguments_are_named_and_change_nothing() {
        let p = Tensor::from_slice(&[1.0f32, 2.0]);
        let g = Tensor::from_slice(&[1.0f32]);
        let v = p.zeros_like();
        let e = rmsprop_step(&[p.shallow_clone()], &[g], &[v.shallow_clone()], &[], &[], &settings(false, 0.0)).unwrap_err();
        assert!(e.to_string().contains("grads"), "{e}");
        let e = rmsprop_step(&[p.shallow_clone()], &[p.zeros_like()], &[v.shallow_clone()], &[], &[], &settings(true, 0.0)).unwrap_err();
        assert!(e.to_string().contains("grad_avgs"), "{e}");
        let e = rmsprop_step(&[p.shallow_clone()], &[p.shallow_clone()], &[v.shallow_clone()], &[], &[], &settings(false, 0.0)).unwrap_err();
        assert!(e.to_string().contains("shares its memory"), "{e}");
        let bad = RmsPropSettings { alpha: 1.5, ..settings(false, 0.0) };
        let e = rmsprop_step(&[p.shallow_clone()], &[p.ones_like()], &[v.shallow_clone()], &[], &[], &bad).unwrap_err();
        assert!(e.to_string().contains("alpha"), "{e}");
        assert_eq!(Vec::<f32>::try_from(&p).unwrap(), vec![1.0, 2.0]);
    }
}
