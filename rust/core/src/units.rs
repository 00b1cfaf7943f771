//! Stochastic activation units on `tch` (paper section 4.1), plus the NoisyNet rival.
//!
//! They operate on tensors shared with PyTorch (no copies): autograd runs through them in
//! torch's own engine and noise comes from torch's default generator, so `torch.manual_seed`
//! controls it. Every unit also accepts its noise explicitly, to replay a rollout's samples.

use tch::{Kind, Tensor};

use crate::error::{CoreError, Result};

/// The non-linearity the heads read (`act(cat[x, z])`); the paper's code uses leaky ReLU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    LeakyRelu,
    Relu,
    Tanh,
    Identity,
    /// Concatenated ReLU, `cat[relu(v), relu(-v)]` (doubles the width).
    CRelu,
}

impl Activation {
    pub fn parse(s: &str) -> Result<Self> {
        Ok(match s {
            "leaky_relu" => Activation::LeakyRelu,
            "relu" => Activation::Relu,
            "tanh" => Activation::Tanh,
            "identity" => Activation::Identity,
            "crelu" => Activation::CRelu,
            _ => return Err(CoreError::invalid("activation", format!("{s:?}"), "'leaky_relu', 'relu', 'tanh', 'identity', 'crelu'")),
        })
    }

    pub fn apply(self, v: &Tensor) -> Result<Tensor> {
        Ok(match self {
            Activation::LeakyRelu => v.f_leaky_relu()?,
            Activation::Relu => v.f_relu()?,
            Activation::Tanh => v.f_tanh()?,
            Activation::Identity => v.shallow_clone(),
            Activation::CRelu => crelu(v)?,
        })
    }
}

/// Which channels of the shared layer carry noise.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoiseMode {
    /// The deterministic twin: `z = mu` (A3C-LSTM).
    None,
    /// SA3C: `x` deterministic, `z = mu + sigma * eps`.
    Half,
    /// FSA3C: both channels noisy.
    Full,
}

impl NoiseMode {
    pub fn parse(s: &str) -> Result<Self> {
        Ok(match s {
            "none" => NoiseMode::None,
            "half" => NoiseMode::Half,
            "full" => NoiseMode::Full,
            _ => return Err(CoreError::invalid("stochastic", format!("{s:?}"), "'half', 'full' or 'none'")),
        })
    }
}

/// CReLU: `cat[relu(v), relu(-v)]` along the last dimension.
pub fn crelu(v: &Tensor) -> Result<Tensor> {
    Ok(Tensor::f_cat(&[v.f_relu()?, v.f_neg()?.f_relu()?], -1)?)
}

fn check_sigma(sigma: f64) -> Result<()> {
    if !(sigma > 0.0 && sigma.is_finite()) {
        return Err(CoreError::invalid("sigma", sigma, "a finite number > 0"));
    }
    Ok(())
}

fn check_shape(name: &'static str, t: &Tensor, want: &[i64]) -> Result<()> {
    if t.size() != want {
        return Err(CoreError::invalid(name, format!("shape {:?}", t.size()), format!("shape {want:?}")));
    }
    Ok(())
}

/// Noise of `shape`: the given tensor (checked) or a fresh N(0, I) draw like `like`.
fn noise(eps: Option<&Tensor>, shape: &[i64], like: &Tensor) -> Result<Tensor> {
    match eps {
        Some(e) => {
            check_shape("eps", e, shape)?;
            Ok(e.shallow_clone())
        }
        None => Ok(Tensor::f_randn(shape, (like.kind(), like.device()))?),
    }
}

/// The stochastic channel alone, `z = mu + sigma * eps`.
pub fn gaussian_activation(mu: &Tensor, sigma: f64, eps: Option<&Tensor>) -> Result<Tensor> {
    if !(sigma >= 0.0 && sigma.is_finite()) {
        return Err(CoreError::invalid("sigma", sigma, "a finite number >= 0"));
    }
    let e = noise(eps, &mu.size(), mu)?;
    Ok(mu.f_add(&e.f_mul_scalar(sigma)?)?)
}

/// Output of the SA layer.
pub struct SaOutput {
    /// `act(cat[x, z])`, shape `(B, dx + dz)` (or `(N, B, ...)` with `n_samples`).
    pub out: Tensor,
    /// The noise used (empty for `NoiseMode::None`), to replay.
    pub eps: Tensor,
}

/// The SA layer (Algorithm 1): `cat[x, mu] = W h + b` in one GEMM (`W` stacks `W_x` over
/// `W_mu`; the last `z_features` outputs are `mu`), `z = mu + sigma * eps` (and
/// `x + sigma * eps_x` in `Full` mode), output `act(cat[x, z])`. The noise is added in place on
/// the GEMM's output, so there is no concatenation. With `n_samples = Some(n)` the noise has a
/// leading sample axis and `h` goes through the GEMM once.
#[allow(clippy::too_many_arguments)]
pub fn stochastic_activation(
    h: &Tensor,
    w: &Tensor,
    b: &Tensor,
    z_features: i64,
    sigma: f64,
    mode: NoiseMode,
    act: Activation,
    eps: Option<&Tensor>,
    n_samples: Option<i64>,
) -> Result<SaOutput> {
    check_sigma(sigma)?;
    if let Some(n) = n_samples {
        if n < 1 {
            return Err(CoreError::invalid("n_samples", n, "an integer >= 1"));
        }
    }
    let width = *w.size().first().unwrap_or(&0);
    if !(0 < z_features && z_features < width) {
        return Err(CoreError::invalid("z_features", z_features, format!("1..{width} (the stochastic part of the {width} outputs)")));
    }
    let mean = h.f_linear(w, Some(b))?;
    // A fresh tensor that the noise and the activation may modify in place (the GEMM's
    // backward needs its inputs, not its output).
    let mut pre = match n_samples {
        Some(n) => {
            let mut reps = vec![n];
            reps.extend(std::iter::repeat_n(1, mean.dim()));
            mean.f_unsqueeze(0)?.f_repeat(reps)?
        }
        None => mean,
    };
    let eps = match mode {
        NoiseMode::None => {
            if eps.is_some() {
                return Err(CoreError::invalid("eps", "noise given", "no noise for stochastic='none'"));
            }
            Tensor::f_empty([0], (h.kind(), h.device()))?
        }
        NoiseMode::Half => {
            let mut shape = pre.size();
            *shape.last_mut().unwrap() = z_features;
            let e = noise(eps, &shape, &pre)?;
            let _ = pre.f_narrow(-1, width - z_features, z_features)?.f_add_(&e.f_mul_scalar(sigma)?)?;
            e
        }
        NoiseMode::Full => {
            let e = noise(eps, &pre.size(), &pre)?;
            let _ = pre.f_add_(&e.f_mul_scalar(sigma)?)?;
            e
        }
    };
    let out = match act {
        Activation::LeakyRelu => pre.f_leaky_relu_()?,
        Activation::Relu => pre.f_relu_()?,
        other => other.apply(&pre)?,
    };
    Ok(SaOutput { out, eps })
}

/// Output of the hierarchical-prior layer.
pub struct HpOutput {
    pub out: Tensor,
    /// The sample `z_t`, to be the next step's `z_{t-1}`.
    pub z: Tensor,
    /// KL(q(z_t | h_t) || N(f_p(z_{t-1}), sigma_p^2)) per sample, summed over units.
    pub kl: Tensor,
    pub eps: Tensor,
}

/// The parameters of HPA3C's layer: the deterministic `x` channel, the posterior mean and
/// log-variance heads, and the prior-mean map `f_p` (each a `Linear`'s weight and bias).
pub struct HierarchicalPriorWeights {
    pub x_w: Tensor,
    pub x_b: Tensor,
    pub mu_w: Tensor,
    pub mu_b: Tensor,
    pub logvar_w: Tensor,
    pub logvar_b: Tensor,
    pub prior_w: Tensor,
    pub prior_b: Tensor,
}

/// HPA3C's layer (section 4.1): learned `log var_t = clamp(W_v h + b_v)`, `z = mu + exp(log var / 2) * eps`,
/// prior `N(W_p g(z_{t-1}) + b_p, exp(prior_logvar))` with `g` identity or CReLU, and the analytic
/// Gaussian KL `0.5 * sum(prior_logvar - logvar + (var + (mu - mu_p)^2) / var_p - 1)`.
#[allow(clippy::too_many_arguments)]
pub fn hierarchical_prior(
    h: &Tensor,
    weights: &HierarchicalPriorWeights,
    z_prev: &Tensor,
    prior_logvar: f64,
    logvar_range: (f64, f64),
    crelu_prior: bool,
    act: Activation,
    eps: Option<&Tensor>,
) -> Result<HpOutput> {
    let (lo, hi) = logvar_range;
    if !(lo < hi && lo.is_finite() && hi.is_finite()) {
        return Err(CoreError::invalid("logvar_range", format!("({lo}, {hi})"), "finite (low, high) with low < high"));
    }
    if !prior_logvar.is_finite() {
        return Err(CoreError::invalid("prior_logvar", prior_logvar, "a finite number"));
    }
    let w = weights;
    let x = h.f_linear(&w.x_w, Some(&w.x_b))?;
    let mu = h.f_linear(&w.mu_w, Some(&w.mu_b))?;
    let logvar = h.f_linear(&w.logvar_w, Some(&w.logvar_b))?.f_clamp(lo, hi)?;
    let e = noise(eps, &mu.size(), &mu)?;
    let z = mu.f_add(&logvar.f_mul_scalar(0.5)?.f_exp()?.f_mul(&e)?)?;
    check_shape("z_prev", z_prev, &mu.size())?;
    let prior_in = if crelu_prior { crelu(z_prev)? } else { z_prev.shallow_clone() };
    let mu_p = prior_in.f_linear(&w.prior_w, Some(&w.prior_b))?;
    let inv_var_p = (-prior_logvar).exp();
    let kl = logvar
        .f_neg()?
        .f_add_scalar(prior_logvar - 1.0)?
        .f_add(&logvar.f_exp()?.f_add(&mu.f_sub(&mu_p)?.f_square()?)?.f_mul_scalar(inv_var_p)?)?
        .f_sum_dim_intlist(-1, false, None::<Kind>)?
        .f_mul_scalar(0.5)?;
    let out = act.apply(&Tensor::f_cat(&[&x, &z], -1)?)?;
    Ok(HpOutput { out, z, kl, eps: e })
}

/// NoisyNet's linear layer: `y = (mu_w + sigma_w * eps_w) x + mu_b + sigma_b * eps_b`.
pub fn noisy_linear(x: &Tensor, mu_w: &Tensor, sigma_w: &Tensor, mu_b: &Tensor, sigma_b: &Tensor, eps_w: &Tensor, eps_b: &Tensor) -> Result<Tensor> {
    check_shape("eps_w", eps_w, &mu_w.size())?;
    check_shape("eps_b", eps_b, &mu_b.size())?;
    // a product then a sum, not addcmul: the same passes over the weight counting autograd's
    // backward (addcmul's multiplies eps by its scale first), and no fused multiply-add, whose
    // other rounding would move every trained NoisyNet off the trajectories its seeds gave so far
    let w = mu_w.f_add(&sigma_w.f_mul(eps_w)?)?;
    let b = mu_b.f_add(&sigma_b.f_mul(eps_b)?)?;
    Ok(x.f_linear(&w, Some(&b))?)
}

/// `f(e) = sgn(e) sqrt(|e|)` of a fresh draw, in place: one pass over the values on the CPU
/// (float32 / float64, contiguous, as `randn` gives), torch's ops elsewhere. The pass takes IEEE's
/// correctly rounded square root, the same bits on every CPU; torch's sqrt kernel is an ulp off
/// on some (AVX2) machines, so its `e.sign() * e.abs().sqrt()` is not the reference there.
fn signed_sqrt(mut e: Tensor) -> Result<Tensor> {
    fn pass<T: Copy>(e: &Tensor, f: impl Fn(T) -> T) {
        let n = e.numel();
        // SAFETY: `e` is a fresh, contiguous CPU tensor of `n` values of `T` that nothing else holds.
        let v = unsafe { std::slice::from_raw_parts_mut(e.data_ptr() as *mut T, n) };
        for x in v.iter_mut() {
            *x = f(*x);
        }
    }
    if e.device() == tch::Device::Cpu && e.is_contiguous() {
        match e.kind() {
            Kind::Float => {
                pass::<f32>(&e, |x| if x == 0.0 { x } else { x.signum() * x.abs().sqrt() });
                return Ok(e);
            }
            Kind::Double => {
                pass::<f64>(&e, |x| if x == 0.0 { x } else { x.signum() * x.abs().sqrt() });
                return Ok(e);
            }
            _ => {}
        }
    }
    let s = e.f_sign()?;
    let _ = e.f_abs_()?.f_sqrt_()?.f_mul_(&s)?;
    Ok(e)
}

/// New NoisyNet noise written into a layer's `(out, in)` and `(out,)` noise tensors, from
/// torch's default generator: independent N(0, 1) per weight, or factorised
/// `eps_w = f(e_out) f(e_in)^T`, `eps_b = f(e_out)` with `f(e) = sgn(e) sqrt(|e|)` (Fortunato et
/// al., eq. 11), `e_in` drawn before `e_out`. In-place tensor ops, so autograd's version counters
/// see the writes; the draws are the values `noisy_noise` returns after the same seed.
pub fn noisy_noise_(eps_w: &mut Tensor, eps_b: &mut Tensor, factorised: bool) -> Result<()> {
    let size = eps_w.size();
    if size.len() != 2 || size.contains(&0) {
        return Err(CoreError::invalid("eps_w", format!("shape {size:?}"), "a non-empty (out_features, in_features) tensor"));
    }
    check_shape("eps_b", eps_b, &[size[0]])?;
    if !matches!(eps_w.kind(), Kind::Float | Kind::Double | Kind::Half | Kind::BFloat16) {
        return Err(CoreError::invalid("eps_w", format!("dtype {:?}", eps_w.kind()), "a floating-point dtype"));
    }
    if eps_b.kind() != eps_w.kind() || eps_b.device() != eps_w.device() {
        return Err(CoreError::invalid(
            "eps_b",
            format!("dtype {:?} on {:?}", eps_b.kind(), eps_b.device()),
            format!("eps_w's dtype {:?} on {:?}", eps_w.kind(), eps_w.device()),
        ));
    }
    if factorised {
        let opts = (eps_w.kind(), eps_w.device());
        let e_in = signed_sqrt(Tensor::f_randn([size[1]], opts)?)?;
        let e_out = signed_sqrt(Tensor::f_randn([size[0]], opts)?)?;
        let _ = e_out.f_outer_out(eps_w, &e_in)?;
        eps_b.f_copy_(&e_out)?;
    } else {
        let _ = eps_w.f_normal_(0.0, 1.0)?;
        let _ = eps_b.f_normal_(0.0, 1.0)?;
    }
    Ok(())
}

/// Fresh NoisyNet noise for an `(out, in)` layer, dtype and device of `like`: the tensors
/// [`noisy_noise_`] fills.
pub fn noisy_noise(out_features: i64, in_features: i64, factorised: bool, like: &Tensor) -> Result<(Tensor, Tensor)> {
    let opts = (like.kind(), like.device());
    let mut w = Tensor::f_empty([out_features, in_features], opts)?;
    let mut b = Tensor::f_empty([out_features], opts)?;
    noisy_noise_(&mut w, &mut b, factorised)?;
    Ok((w, b))
}

/// Bernoulli dropout as a stochastic unit (the appendix's variant): `x * m / (1 - p)`,
/// `m ~ Bernoulli(1 - p)` unless given.
pub fn bernoulli_dropout(x: &Tensor, p: f64, mask: Option<&Tensor>) -> Result<(Tensor, Tensor)> {
    if !(0.0..1.0).contains(&p) {
        return Err(CoreError::invalid("p", p, "a probability in [0, 1)"));
    }
    let m = match mask {
        Some(m) => {
            check_shape("mask", m, &x.size())?;
            m.shallow_clone()
        }
        None => x.f_empty_like()?.f_bernoulli_float_(1.0 - p)?,
    };
    Ok((x.f_mul(&m)?.f_mul_scalar(1.0 / (1.0 - p))?, m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Device;

    fn t(v: &[f64], shape: &[i64]) -> Tensor {
        Tensor::from_slice(v).reshape(shape)
    }

    #[test]
    fn replayed_noise_is_exact_and_gradient_is_identity() {
        let mu = Tensor::from_slice(&[0.5f64, -1.0, 2.0]).set_requires_grad(true);
        let eps = Tensor::from_slice(&[1.0f64, 0.0, -2.0]);
        let z = gaussian_activation(&mu, 0.1, Some(&eps)).unwrap();
        assert!(z.allclose(&Tensor::from_slice(&[0.6f64, -1.0, 1.8]), 1e-12, 1e-12, false));
        z.sum(Kind::Double).backward();
        assert!(mu.grad().allclose(&Tensor::ones([3], (Kind::Double, Device::Cpu)), 0.0, 0.0, false));
        assert!(gaussian_activation(&mu, -1.0, None).is_err());
        assert!(gaussian_activation(&mu, 0.1, Some(&Tensor::zeros([2], (Kind::Double, Device::Cpu)))).is_err());
    }

    #[test]
    fn sa_layer_half_full_none() {
        let h = t(&[1.0, 2.0], &[1, 2]);
        let w = t(&[1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0], &[4, 2]);
        let b = t(&[0.0, 0.0, 0.0, 0.0], &[4]);
        let eps = t(&[1.0, -1.0], &[1, 2]);
        let half = stochastic_activation(&h, &w, &b, 2, 0.5, NoiseMode::Half, Activation::Identity, Some(&eps), None).unwrap();
        assert!(half.out.allclose(&t(&[1.0, 2.0, 1.5, 1.5], &[1, 4]), 1e-12, 1e-12, false));
        let eps4 = t(&[1.0, 1.0, 1.0, 1.0], &[1, 4]);
        let full = stochastic_activation(&h, &w, &b, 2, 0.5, NoiseMode::Full, Activation::Identity, Some(&eps4), None).unwrap();
        assert!(full.out.allclose(&t(&[1.5, 2.5, 1.5, 2.5], &[1, 4]), 1e-12, 1e-12, false));
        let none = stochastic_activation(&h, &w, &b, 2, 0.5, NoiseMode::None, Activation::Identity, None, None).unwrap();
        assert!(none.out.allclose(&t(&[1.0, 2.0, 1.0, 2.0], &[1, 4]), 0.0, 0.0, false));
        let multi = stochastic_activation(&h, &w, &b, 2, 0.5, NoiseMode::Half, Activation::Relu, None, Some(7)).unwrap();
        assert_eq!(multi.out.size(), vec![7, 1, 4]);
        let twins = stochastic_activation(&h, &w, &b, 2, 0.5, NoiseMode::None, Activation::LeakyRelu, None, Some(3)).unwrap();
        assert_eq!(twins.out.size(), vec![3, 1, 4]);
        assert!(stochastic_activation(&h, &w, &b, 2, 0.0, NoiseMode::Half, Activation::Relu, None, None).is_err());
        assert!(stochastic_activation(&h, &w, &b, 2, 0.5, NoiseMode::Half, Activation::Relu, Some(&eps4), None).is_err());
        assert!(stochastic_activation(&h, &w, &b, 4, 0.5, NoiseMode::Half, Activation::Relu, None, None).is_err());
    }

    #[test]
    fn parse_rejects_unknown_names() {
        assert!(NoiseMode::parse("quarter").is_err());
        assert!(Activation::parse("gelu").is_err());
        assert_eq!(NoiseMode::parse("full").unwrap(), NoiseMode::Full);
    }

    #[test]
    fn dropout_keeps_expectation() {
        let x = Tensor::ones([20000], (Kind::Double, Device::Cpu));
        let (y, m) = bernoulli_dropout(&x, 0.25, None).unwrap();
        let mean = y.mean(Kind::Double).double_value(&[]);
        assert!((mean - 1.0).abs() < 0.03, "{mean}");
        let (y2, _) = bernoulli_dropout(&x, 0.25, Some(&m)).unwrap();
        assert!(y.allclose(&y2, 0.0, 0.0, false));
        assert!(bernoulli_dropout(&x, 1.0, None).is_err());
    }

    #[test]
    fn hp_layer_kl_is_zero_when_posterior_equals_prior() {
        // h = 0: mu = b_mu, logvar = b_lv; the prior maps z_prev = 0 to b_p. Equal means and
        // variances give KL 0; a unit mean shift gives 0.5 * dz / var_p.
        let (dz, lv) = (3i64, -2.0f64);
        let opts = (Kind::Double, Device::Cpu);
        let weights = |mu_b: f64| HierarchicalPriorWeights {
            x_w: Tensor::ones([2, 4], opts),
            x_b: Tensor::zeros([2], opts),
            mu_w: Tensor::ones([dz, 4], opts),
            mu_b: Tensor::full([dz], mu_b, opts),
            logvar_w: Tensor::ones([dz, 4], opts),
            logvar_b: Tensor::full([dz], lv, opts),
            prior_w: Tensor::ones([dz, dz], opts),
            prior_b: Tensor::full([dz], 0.5, opts),
        };
        let h = Tensor::zeros([5, 4], opts);
        let z_prev = Tensor::zeros([5, dz], opts);
        let eps = Tensor::zeros([5, dz], opts);
        let same = hierarchical_prior(&h, &weights(0.5), &z_prev, lv, (-10.0, 10.0), false, Activation::Identity, Some(&eps)).unwrap();
        assert_eq!(same.out.size(), vec![5, 2 + dz]);
        assert!(same.kl.allclose(&Tensor::zeros([5], opts), 0.0, 1e-12, false));
        assert!(same.z.allclose(&Tensor::full([5, dz], 0.5, opts), 0.0, 1e-12, false));
        let shifted = hierarchical_prior(&h, &weights(1.5), &z_prev, lv, (-10.0, 10.0), true, Activation::Relu, Some(&eps));
        assert!(shifted.is_err(), "CReLU doubles the prior's input: a (dz, dz) prior_w does not fit");
        let shifted = hierarchical_prior(&h, &weights(1.5), &z_prev, lv, (-10.0, 10.0), false, Activation::Relu, Some(&eps)).unwrap();
        let want = 0.5 * dz as f64 / lv.exp();
        assert!(shifted.kl.allclose(&Tensor::full([5], want, opts), 1e-12, 1e-12, false));
        assert!(hierarchical_prior(&h, &weights(0.5), &z_prev, lv, (1.0, -1.0), false, Activation::Relu, None).is_err());
    }

    #[test]
    fn noisy_noise_fills_in_place_rank_one_and_refuses_bad_tensors() {
        let opts = (Kind::Double, Device::Cpu);
        let (mut w, mut b) = (Tensor::zeros([4, 7], opts), Tensor::zeros([4], opts));
        let ptr = w.data_ptr();
        noisy_noise_(&mut w, &mut b, true).unwrap();
        assert_eq!(w.data_ptr(), ptr);
        // eps_w = f(e_out) f(e_in)^T with eps_b = f(e_out): every column is eps_b times one number
        let row = w.get(0).f_div_scalar(b.double_value(&[0])).unwrap();
        assert!(w.allclose(&b.unsqueeze(1).f_mul(&row.unsqueeze(0)).unwrap(), 1e-12, 1e-12, false));
        noisy_noise_(&mut w, &mut b, false).unwrap();
        assert!(w.std(true).double_value(&[]) > 0.3);
        assert!(noisy_noise_(&mut Tensor::zeros([4], opts), &mut b, true).is_err());
        assert!(noisy_noise_(&mut w, &mut Tensor::zeros([5], opts), true).is_err());
        assert!(noisy_noise_(&mut w, &mut Tensor::zeros([4], (Kind::Float, Device::Cpu)), true).is_err());
        assert!(noisy_noise_(&mut Tensor::zeros([4, 7], (Kind::Int64, Device::Cpu)), &mut Tensor::zeros([4], (Kind::Int64, Device::Cpu)), true).is_err());
    }
}
