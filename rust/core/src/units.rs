//! Stochastic activation units on `tch` (paper section 4.1). They operate on tensors shared
//! with PyTorch, so autograd runs through them and noise comes from torch's own generator.

use tch::Tensor;

use crate::error::{CoreError, Result};

/// The stochastic channel of an SA unit: `z = mu + sigma * eps`, `eps ~ N(0, I)`
/// drawn from torch's default generator unless `eps` is given (to replay a rollout's noise).
pub fn gaussian_activation(mu: &Tensor, sigma: f64, eps: Option<&Tensor>) -> Result<Tensor> {
    if !(sigma >= 0.0 && sigma.is_finite()) {
        return Err(CoreError::invalid("sigma", sigma, "a finite number >= 0"));
    }
    let noise = match eps {
        Some(e) => {
            if e.size() != mu.size() {
                return Err(CoreError::invalid("eps", format!("shape {:?}", e.size()), format!("shape {:?}", mu.size())));
            }
            e.shallow_clone()
        }
        None => mu.f_randn_like()?,
    };
    Ok(mu.f_add(&noise.f_mul_scalar(sigma)?)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, Kind};

    #[test]
    fn replayed_noise_is_exact_and_gradient_is_identity() {
        let mu = Tensor::from_slice(&[0.5f64, -1.0, 2.0]).set_requires_grad(true);
        let eps = Tensor::from_slice(&[1.0f64, 0.0, -2.0]);
        let z = gaussian_activation(&mu, 0.1, Some(&eps)).unwrap();
        let want = Tensor::from_slice(&[0.6f64, -1.0, 1.8]);
        assert!(z.allclose(&want, 1e-12, 1e-12, false));
        z.sum(Kind::Double).backward();
        assert!(mu.grad().allclose(&Tensor::ones([3], (Kind::Double, Device::Cpu)), 0.0, 0.0, false));
        assert!(gaussian_activation(&mu, -1.0, None).is_err());
        assert!(gaussian_activation(&mu, 0.1, Some(&Tensor::zeros([2], (Kind::Double, Device::Cpu)))).is_err());
    }
}
